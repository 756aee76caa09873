#include "sa_rl/algorithms/off_policy.h"

#include <algorithm>

#include "sa_rl/algorithms/ddpg.h"
#include "sa_rl/algorithms/dqn.h"
#include "sa_rl/attacks/ball_search.h"
#include "sa_rl/common/error.h"

namespace sa_rl::algorithms {

namespace {

class DdpgAlgorithm : public OffPolicyAlgorithm {
 public:
  DdpgAlgorithm(int observation_size, int action_size, const DdpgConfig& c, uint64_t seed)
      : learner_(observation_size, action_size, c, seed) {
    name_ = c.regularizer == Regularizer::kNone
                ? "ddpg"
                : std::string("sa_ddpg_") + regularizer_name(c.regularizer);
    static_cast<OffPolicyConfig&>(settings_) = c;
    settings_.exploration = {c.ou_theta, c.ou_sigma, c.ou_dt, 0.0};
    settings_.best_from_steps =
        c.regularizer == DdpgConfig::Regularizer::kNone ? 0 : c.eps_start_steps + c.eps_ramp_steps;
  }
  const std::string& name() const override { return name_; }
  const OffPolicySettings& settings() const override { return settings_; }
  OffPolicyStats update(const TransitionBatch& batch, const nn::Matrix&,
                        int64_t env_steps) override {
    const DdpgStats s = learner_.update(batch, env_steps);
    return {s.actor_loss, s.critic_loss,         s.q_mean, s.regularizer,
            s.robust_eps, s.regularizer_seconds, {}};
  }
  PolicySnapshot snapshot(int64_t) const override {
    PolicySnapshot s;
    s.algorithm = name_;
    s.policy.network = learner_.actor();
    s.policy.eps_scale = learner_.config().state_std;
    s.policy.action_scale = learner_.config().action_std;
    s.value = learner_.critic();
    s.exploration = settings_.exploration;
    return s;
  }
  std::vector<std::pair<std::string, const nn::Network*>> networks() const override {
    return {{"policy", &learner_.actor()},
            {"value", &learner_.critic()},
            {"target_policy", &learner_.target_actor()},
            {"target_value", &learner_.target_critic()}};
  }
  void restore(const std::map<std::string, nn::Network>& n, int64_t) override {
    for (const char* key : {"policy", "value", "target_policy", "target_value"}) {
      if (n.count(key) == 0)
        throw InputError(std::string("ddpg checkpoint: no ") + key + " network");
    }
    learner_.restore(n.at("policy"), n.at("value"), n.at("target_policy"), n.at("target_value"));
  }
  std::vector<std::pair<std::string, nn::Adam*>> optimizers() override {
    const auto o = learner_.optimizers();
    return {{"policy", o[0]}, {"value", o[1]}};
  }
  Rng& rng() override { return learner_.rng(); }

 private:
  DdpgLearner learner_;
  std::string name_;
  OffPolicySettings settings_;
};

class DqnAlgorithm : public OffPolicyAlgorithm {
 public:
  DqnAlgorithm(const OffPolicyTask& task, const DqnConfig& c, uint64_t seed)
      : learner_(task.image, task.observation_size, task.num_actions, c, seed) {
    name_ = c.regularizer != Regularizer::kNone
                ? std::string("sa_dqn_") + regularizer_name(c.regularizer)
                : (c.adv_train_ratio > 0 ? "adv_dqn" : "dqn");
    static_cast<OffPolicyConfig&>(settings_) = c;
    settings_.discrete = true;
    settings_.prioritized = c.prioritized;
    settings_.per_alpha = c.per_alpha;
    // The reference selects models once the bound's beta is 0 (robust runs) or after 80% of
    // training (vanilla).
    settings_.best_from_steps = c.regularizer != DqnConfig::Regularizer::kNone
                                    ? c.eps_start_steps + c.eps_ramp_steps
                                    : static_cast<int64_t>(0.8 * c.total_steps);
  }
  const std::string& name() const override { return name_; }
  const OffPolicySettings& settings() const override { return settings_; }
  OffPolicyStats update(const TransitionBatch& batch, const nn::Matrix& weights,
                        int64_t env_steps) override {
    DqnStats s = learner_.update(batch, weights, env_steps);
    return {0.0,
            s.td_loss,
            s.q_mean,
            s.regularizer,
            s.robust_eps,
            s.regularizer_seconds,
            std::move(s.priorities)};
  }
  double per_beta(int64_t env_steps) const override { return learner_.config().beta_at(env_steps); }
  PolicySnapshot snapshot(int64_t env_steps) const override {
    const DqnConfig& c = learner_.config();
    PolicySnapshot s;
    s.algorithm = name_;
    s.policy.network = learner_.q();
    s.epsilon = c.epsilon_at(env_steps);
    if (c.adv_train_ratio > 0) {
      s.adv_ratio = c.adv_train_ratio;
      s.adv_eps = c.eps_at(env_steps);
      s.adv_steps = c.adv_train_steps;
    }
    return s;
  }
  std::vector<std::pair<std::string, const nn::Network*>> networks() const override {
    return {{"policy", &learner_.q()}, {"target_policy", &learner_.target_q()}};
  }
  void restore(const std::map<std::string, nn::Network>& n, int64_t updates) override {
    for (const char* key : {"policy", "target_policy"}) {
      if (n.count(key) == 0)
        throw InputError(std::string("dqn checkpoint: no ") + key + " network");
    }
    learner_.restore(n.at("policy"), n.at("target_policy"), updates);
  }
  std::vector<std::pair<std::string, nn::Adam*>> optimizers() override {
    return {{"policy", &learner_.optimizer()}};
  }
  Rng& rng() override { return learner_.rng(); }

 private:
  DqnLearner learner_;
  std::string name_;
  OffPolicySettings settings_;
};

}  // namespace

OffPolicyTask OffPolicyTask::of(const envs::Env& env) {
  return {env.observation_size(), env.action_size(), env.num_actions(), env.observation_shape()};
}

bool is_off_policy_family(const std::string& family) {
  return family == "ddpg" || family == "sa_ddpg" || family == "dqn" || family == "sa_dqn";
}

std::unique_ptr<OffPolicyAlgorithm> make_off_policy_algorithm(const std::string& family,
                                                              const ConfigNode* config,
                                                              int observation_size, int action_size,
                                                              uint64_t seed) {
  return make_off_policy_algorithm(family, config,
                                   OffPolicyTask{observation_size, action_size, 0, {}}, seed);
}

std::unique_ptr<OffPolicyAlgorithm> make_off_policy_algorithm(const std::string& family,
                                                              const ConfigNode* config,
                                                              const OffPolicyTask& task,
                                                              uint64_t seed) {
  if (!is_off_policy_family(family))
    throw InputError(
        "algorithm: expected ddpg, sa_ddpg, dqn or sa_dqn for an off-policy learner, got '" +
        family + "'");
  const std::string where = config != nullptr ? config->file() + ": " : std::string();
  const bool discrete_family = family == "dqn" || family == "sa_dqn";
  if (discrete_family != (task.num_actions > 0)) {
    throw InputError("algorithm: " + family + " needs a task with " +
                     (discrete_family ? "discrete actions (e.g. MinAtar/*)"
                                      : "continuous actions (e.g. the MuJoCo tasks)"));
  }
  if (discrete_family) {
    const DqnConfig c = config != nullptr ? DqnConfig::from_config(*config) : DqnConfig{};
    if (family == "dqn" && c.regularizer != DqnConfig::Regularizer::kNone)
      throw InputError(where + "regularizer: algorithm dqn trains without one; use sa_dqn");
    if (family == "sa_dqn" && c.regularizer == DqnConfig::Regularizer::kNone)
      throw InputError(where + "regularizer: algorithm sa_dqn needs convex or pgd");
    return std::make_unique<DqnAlgorithm>(task, c, seed);
  }
  const int observation_size = task.observation_size, action_size = task.action_size;
  const DdpgConfig c = config != nullptr ? DdpgConfig::from_config(*config) : DdpgConfig{};
  if (family == "ddpg" && c.regularizer != DdpgConfig::Regularizer::kNone)
    throw InputError(where + "regularizer: algorithm ddpg trains without one; use sa_ddpg");
  if (family == "sa_ddpg" && c.regularizer == DdpgConfig::Regularizer::kNone)
    throw InputError(where + "regularizer: algorithm sa_ddpg needs sgld or convex");
  try {
    c.check_sizes(observation_size, action_size);
  } catch (const InputError& e) {
    throw InputError(where + e.what());
  }
  return std::make_unique<DdpgAlgorithm>(observation_size, action_size, c, seed);
}

void add_transitions(ReplayBuffer& buffer, const StepChunk& chunk, bool bootstrap_truncated,
                     PrioritizedSampler* sampler) {
  const Eigen::Index rows = chunk.raw_observations.rows();
  if (chunk.next_raw_observations.rows() != rows ||
      chunk.next_raw_observations.cols() != chunk.raw_observations.cols()) {
    throw InputError("next_observations: an off-policy chunk needs one per step");
  }
  if (chunk.raw_observations.cols() != buffer.observation_size() ||
      chunk.actions.cols() != buffer.action_size()) {
    throw InputError("the chunk's observation or action size does not match the replay buffer");
  }
  for (Eigen::Index r = 0; r < rows; ++r) {
    const auto i = static_cast<size_t>(r);
    const bool done = chunk.terminated[i] || (chunk.truncated[i] && !bootstrap_truncated);
    const int64_t slot =
        buffer.add(chunk.raw_observations.row(r).data(), chunk.actions.row(r).data(),
                   chunk.rewards(r, 0), chunk.next_raw_observations.row(r).data(), done);
    if (sampler != nullptr) sampler->on_insert(slot);
  }
}

}  // namespace sa_rl::algorithms
