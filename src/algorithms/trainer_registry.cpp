// The algorithm registry: one entry per algorithm the learner node can host. Adding one: its
// trainer in files of its own, and one entry below (docs/architecture.md, "Adding an algorithm").

#include "sa_rl/algorithms/ppo_trainer.h"
#include "sa_rl/algorithms/recurrent_ppo_trainer.h"
#include "sa_rl/algorithms/trainer.h"
#include "sa_rl/algorithms/wocar_trainer.h"
#include "sa_rl/common/error.h"
#include "sa_rl/envs/env.h"

namespace sa_rl::algorithms {
namespace {

// DDPG's and DQN's trainers: the family's algorithm over the task, inside OffPolicyTrainer.
std::unique_ptr<Trainer> make_off_policy_trainer(const std::string& family,
                                                 const TrainerSetup& setup) {
  if (!setup.victim.victim.empty())
    throw InputError("~victim: the adversary trains with algorithm ppo, unattacked");
  if (setup.total_steps < 0)
    throw InputError("~total_steps: expected an integer >= 0 (0: the config's)");
  const auto env = envs::make_env(setup.env);
  auto algorithm = make_off_policy_algorithm(family, setup.config ? &*setup.config : nullptr,
                                             OffPolicyTask::of(*env), setup.seed);
  return std::make_unique<OffPolicyTrainer>(setup.env, std::move(algorithm),
                                            env->observation_size(), env->action_size(),
                                            setup.total_steps, setup.seed);
}

}  // namespace

const char* policy_kind_name(PolicyKind kind) {
  switch (kind) {
    case PolicyKind::kDeterministic:
      return "deterministic";
    case PolicyKind::kQNetwork:
      return "q_network";
    case PolicyKind::kRecurrentGaussian:
      return "recurrent_gaussian";
    default:
      return "gaussian";
  }
}

const char* certificate_kind(PolicyKind kind) {
  switch (kind) {
    case PolicyKind::kDeterministic:
      return "action";
    case PolicyKind::kQNetwork:
      return "dqn";
    case PolicyKind::kRecurrentGaussian:
      return "";
    default:
      return "kl";
  }
}

PolicyKind parse_policy_kind(const std::string& name, const std::string& where) {
  for (PolicyKind k : {PolicyKind::kGaussian, PolicyKind::kDeterministic, PolicyKind::kQNetwork,
                       PolicyKind::kRecurrentGaussian})
    if (name == policy_kind_name(k)) return k;
  throw InputError(where + ": unknown policy kind '" + name +
                   "' (expected gaussian, deterministic, q_network or recurrent_gaussian)");
}

const std::vector<AlgorithmInfo>& trainer_registry() {
  using F = Family;
  using K = PolicyKind;
  static const std::vector<AlgorithmInfo> registry = {
      {"ppo", F::kOnPolicy, K::kGaussian, "ppo", "PPO (also trains learned adversaries: ~victim)",
       {"ppo"}, [](const TrainerSetup& s) { return make_ppo_trainer(s, false); }},
      {"sa_ppo", F::kOnPolicy, K::kGaussian, "sa_ppo_sgld",
       "SA-PPO: PPO with the SA regularizer (sgld or convex, as the config says)",
       {"sa_ppo_sgld", "sa_ppo_convex"},
       [](const TrainerSetup& s) { return make_ppo_trainer(s, true); }},
      {"atla_ppo", F::kOnPolicy, K::kGaussian, "atla_ppo",
       "ATLA: PPO alternating with its learned adversary",
       {"atla_ppo"}, [](const TrainerSetup& s) { return make_atla_trainer(s, false); }},
      {"atla_sa_ppo", F::kOnPolicy, K::kGaussian, "atla_sa_ppo_sgld",
       "ATLA with SA-PPO's regularizer on the agent",
       {"atla_sa_ppo_sgld", "atla_sa_ppo_convex"},
       [](const TrainerSetup& s) { return make_atla_trainer(s, true); }},
      {"pa_atla_ppo", F::kOnPolicy, K::kGaussian, "pa_atla_ppo",
       "PA-ATLA: ATLA against PA-AD's director, with SA-PPO's regularizer on the agent",
       {"pa_atla_ppo_sgld", "pa_atla_ppo_convex"},
       [](const TrainerSetup& s) { return make_atla_trainer(s, true, AdversaryKind::kPolicy); }},
      {"wocar_ppo", F::kOnPolicy, K::kGaussian, "wocar_ppo",
       "WocaR-PPO: PPO with a worst-attack value in its advantage (and the SA regularizer)",
       {"wocar_ppo"}, [](const TrainerSetup& s) { return make_wocar_trainer(s); }},
      {"ppo_lstm", F::kOnPolicy, K::kRecurrentGaussian, "ppo_lstm",
       "PPO with an LSTM policy and value (the reference's vanilla_ppo_lstm)",
       {"ppo_lstm"}, [](const TrainerSetup& s) { return make_recurrent_ppo_trainer(s, false); }},
      {"sa_ppo_lstm", F::kOnPolicy, K::kRecurrentGaussian, "sa_ppo_lstm_sgld",
       "SA-PPO with an LSTM policy: the SA regularizer (sgld) on sequences",
       {"sa_ppo_lstm_sgld"},
       [](const TrainerSetup& s) { return make_recurrent_ppo_trainer(s, true); }},
      {"atla_ppo_lstm", F::kOnPolicy, K::kRecurrentGaussian, "atla_ppo_lstm",
       "ATLA with an LSTM agent and an LSTM adversary (the reference's atla_ppo_lstm)",
       {"atla_ppo_lstm"},
       [](const TrainerSetup& s) {
         return make_atla_trainer(s, false, AdversaryKind::kState, true);
       }},
      {"atla_sa_ppo_lstm", F::kOnPolicy, K::kRecurrentGaussian, "atla_sa_ppo_lstm_sgld",
       "ATLA with LSTM policies and SA-PPO's regularizer on the agent (the reference's "
       "atla_lstm_sappo)",
       {"atla_sa_ppo_lstm_sgld"},
       [](const TrainerSetup& s) {
         return make_atla_trainer(s, true, AdversaryKind::kState, true);
       }},
      {"ddpg", F::kOffPolicy, K::kDeterministic, "ddpg", "DDPG",
       {"ddpg"}, [](const TrainerSetup& s) { return make_off_policy_trainer("ddpg", s); }},
      {"sa_ddpg", F::kOffPolicy, K::kDeterministic, "sa_ddpg_sgld",
       "SA-DDPG: DDPG with the SA regularizer (sgld or convex)",
       {"sa_ddpg_sgld", "sa_ddpg_convex"},
       [](const TrainerSetup& s) { return make_off_policy_trainer("sa_ddpg", s); }},
      {"dqn", F::kOffPolicy, K::kQNetwork, "dqn",
       "DQN (with adv_train_ratio > 0: the adversarial-training baseline)",
       {"dqn", "adv_dqn"}, [](const TrainerSetup& s) { return make_off_policy_trainer("dqn", s); }},
      {"sa_dqn", F::kOffPolicy, K::kQNetwork, "sa_dqn_pgd",
       "SA-DQN: DQN with the SA hinge (convex or pgd)",
       {"sa_dqn_convex", "sa_dqn_pgd"},
       [](const TrainerSetup& s) { return make_off_policy_trainer("sa_dqn", s); }},
  };
  return registry;
}

std::string algorithm_names() {
  const auto& r = trainer_registry();
  std::string names;
  for (size_t i = 0; i < r.size(); ++i) {
    if (i > 0) names += i + 1 == r.size() ? " or " : ", ";
    names += r[i].name;
  }
  return names;
}

const AlgorithmInfo& find_algorithm(const std::string& name, const std::string& where) {
  for (const AlgorithmInfo& a : trainer_registry())
    if (a.name == name) return a;
  throw InputError(where + ": unknown algorithm '" + name + "' (expected " + algorithm_names() +
                   ")");
}

PolicyKind policy_kind_of_trained(const std::string& trained, const std::string& where) {
  for (const AlgorithmInfo& a : trainer_registry())
    for (const std::string& n : a.trained_names)
      if (n == trained) return a.policy_kind;
  throw InputError(where + ": '" + trained + "' is no algorithm's run (expected a run of " +
                   algorithm_names() + ")");
}

std::unique_ptr<Trainer> make_trainer(const std::string& algorithm, const TrainerSetup& setup) {
  return find_algorithm(algorithm, "~algorithm").make(setup);
}

}  // namespace sa_rl::algorithms
