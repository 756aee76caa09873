#pragma once

// Short fixed-seed trainings of every registered algorithm, driven straight through the learners
// (the path the learner node took before the trainer interface existed): the reference that
// test_trainer.cpp holds the trainers to, bit for bit. Each run collects with one actor of two
// env copies whose filter is the learner's, frozen, as the actor node's is.

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "sa_rl/algorithms/actor_stream.h"
#include "sa_rl/algorithms/adversary_mdp.h"
#include "sa_rl/algorithms/atla.h"
#include "sa_rl/algorithms/collectors.h"
#include "sa_rl/algorithms/ddpg.h"
#include "sa_rl/algorithms/dqn.h"
#include "sa_rl/algorithms/off_policy.h"
#include "sa_rl/algorithms/ddpg.h"
#include "sa_rl/algorithms/dqn.h"
#include "sa_rl/algorithms/ppo.h"
#include "sa_rl/algorithms/rate_limiter.h"
#include "sa_rl/common/config.h"
#include "sa_rl/envs/env.h"
#include "sa_rl/envs/vector_env.h"

namespace sa_rl::test {

// FNV-1a over the bytes of float vectors: one number per set of parameters.
class ParameterHash {
 public:
  void add(const std::vector<float>& values) {
    for (float v : values) {
      uint32_t bits = 0;
      std::memcpy(&bits, &v, sizeof bits);
      for (int k = 0; k < 4; ++k) {
        hash_ ^= (bits >> (8 * k)) & 0xffu;
        hash_ *= 0x100000001b3ULL;
      }
    }
  }
  void add(const nn::Network& n) { add(n.parameters()); }
  uint64_t value() const { return hash_; }

 private:
  uint64_t hash_ = 0xcbf29ce484222325ULL;
};

// The small settings of each run (tiny networks, few steps), as YAML.
inline std::string golden_ppo_yaml(const std::string& regularizer) {
  std::string y =
      "steps_per_iteration: 64\nepochs: 2\nminibatches: 2\nhidden: [16, 16]\n"
      "entropy_coeff: 0.01\n";
  if (!regularizer.empty())
    y += "regularizer: " + regularizer + "\nrobust_eps: 0.05\nrobust_eps_ramp: 0.5\nsgld_steps: 3\n";
  return y;
}

inline std::string golden_atla_yaml(bool regularized) {
  std::string agent = "  steps_per_iteration: 64\n  epochs: 2\n  minibatches: 2\n  hidden: [16, 16]\n";
  if (regularized) agent += "  regularizer: sgld\n  robust_eps: 0.05\n  robust_eps_ramp: 0.5\n";
  return "eps: 0.05\nagent:\n" + agent +
         "adversary:\n  epochs: 2\n  minibatches: 2\n  hidden: [16, 16]\n  entropy_coeff: 0.001\n";
}

inline std::string golden_ddpg_yaml(const std::string& regularizer) {
  std::string y =
      "hidden: [16, 16]\nbatch_size: 16\nreplay_capacity: 2000\nwarmup_steps: 64\n"
      "total_steps: 256\npublish_every: 16\neval_every: 0\n";
  if (!regularizer.empty())
    y += "regularizer: " + regularizer +
         "\nrobust_eps: 0.1\neps_start_steps: 96\neps_ramp_steps: 64\nsgld_steps: 2\n"
         "state_std: [1, 1, 1, 1]\n";
  return y;
}

// ppo_lstm, sa_ppo_lstm: small recurrent networks, windows shorter than the iteration's 32 steps
// per copy (so that truncation between windows is exercised).
inline std::string golden_ppo_lstm_yaml(bool regularized) {
  std::string y = "steps_per_iteration: 64\nepochs: 2\nhidden: [8, 8]\nhistory_length: 12\n"
                  "entropy_coeff: 0.01\n";
  if (regularized) y += "regularizer: sgld\nrobust_eps: 0.05\nrobust_eps_ramp: 0.5\nsgld_steps: 2\n";
  return y;
}

// ATLA with LSTM policies: small networks and windows, the agent regularized or not.
inline std::string golden_atla_lstm_yaml(bool regularized) {
  std::string agent = "  steps_per_iteration: 64\n  epochs: 2\n  hidden: [8, 8]\n";
  if (regularized) agent += "  regularizer: sgld\n  robust_eps: 0.05\n  robust_eps_ramp: 0.5\n  sgld_steps: 2\n";
  return "eps: 0.05\nhistory_length: 12\nagent:\n" + agent +
         "adversary:\n  epochs: 2\n  hidden: [8, 8]\n  entropy_coeff: 0.001\n";
}

// PA-ATLA: ATLA's regularized settings with PA-AD's director as the adversary.
inline std::string golden_pa_atla_yaml() { return "adversary_kind: paad\n" + golden_atla_yaml(true); }

// WocaR-PPO: the PPO settings above with SGLD, and a small worst-Q update.
inline std::string golden_wocar_yaml() {
  return golden_ppo_yaml("sgld") +
         "q_epochs: 2\nq_hidden: [16, 16]\nq_lr: 0.001\ntau: 0.01\nq_weight: 0.8\n"
         "weight_schedule: linear\nworst_steps: 5\n";
}

inline std::string golden_dqn_yaml(const std::string& extra) {
  return "conv_channels: 4\nhidden: 16\nbatch_size: 8\nreplay_capacity: 2000\nwarmup_steps: 64\n"
         "total_steps: 192\npublish_every: 16\neval_every: 0\ntarget_update: 20\n"
         "epsilon_decay_steps: 64\n" +
         extra;
}

constexpr int kGoldenIterations = 3;  // on-policy iterations (ATLA: rounds)
constexpr uint64_t kGoldenSeed = 11;
constexpr const char* kGoldenTask = "InvertedPendulum-v2";
constexpr const char* kGoldenGame = "MinAtar/Breakout-v1";

// One iteration's learner side as the node did it: segments in stream order, the reward filter
// restarted on a gap, learner_batch per segment, one update.
inline algorithms::PpoStats golden_ppo_update(algorithms::PpoLearner& learner,
                                              nn::ObservationFilter& filter,
                                              algorithms::RewardScaler& scaler,
                                              const algorithms::PpoConfig& config,
                                              algorithms::StepChunk chunk, double progress,
                                              double progress_step) {
  std::vector<algorithms::StepChunk> chunks;
  chunks.push_back(std::move(chunk));
  const algorithms::StreamId stream{1, 77};
  std::vector<algorithms::PpoBatch> batches{
      algorithms::learner_batch(chunks, stream.group(), filter, scaler, config)};
  return learner.update(algorithms::concatenate(batches), progress, progress_step);
}

// PPO or SA-PPO: kGoldenIterations iterations; the hash of policy mean, log std and value.
inline uint64_t golden_ppo_direct(const std::string& yaml) {
  const algorithms::PpoConfig config =
      algorithms::PpoConfig::from_config(ConfigNode::from_string(yaml, "golden"));
  envs::VectorEnv env(kGoldenTask, 2, kGoldenSeed, 1);
  const int obs = env.observation_size(), act = env.action_size();
  algorithms::PpoLearner learner(obs, act, config, kGoldenSeed);
  nn::ObservationFilter filter(obs, config.observation_clip), actor_filter(obs, 10.0);
  algorithms::RewardScaler scaler(config.gamma);
  algorithms::RolloutCollector collector(env, actor_filter, 10.0);
  Rng actor_rng(kGoldenSeed + 1);
  for (int i = 0; i < kGoldenIterations; ++i) {
    algorithms::StepChunk chunk = collector.collect_steps(
        learner.policy(), learner.value_function(), config.steps_per_iteration / 2, actor_rng);
    golden_ppo_update(learner, filter, scaler, config, std::move(chunk),
                      static_cast<double>(i) / kGoldenIterations, 1.0 / kGoldenIterations);
  }
  ParameterHash h;
  h.add(learner.policy().mean);
  h.add(learner.policy().log_std);
  h.add(learner.value_function());
  return h.value();
}

// ATLA: rounds of one agent and one adversary iteration; the agent collects perturbed by samples
// of the adversary, the adversary on the agent's adversary MDP.
inline uint64_t golden_atla_direct(const std::string& yaml) {
  const algorithms::AtlaConfig c =
      algorithms::AtlaConfig::from_config(ConfigNode::from_string(yaml, "golden"));
  envs::VectorEnv env(kGoldenTask, 2, kGoldenSeed, 1);
  const int obs = env.observation_size(), act = env.action_size();
  algorithms::PpoLearner agent(obs, act, c.agent, kGoldenSeed);
  algorithms::PpoLearner adversary(obs, obs, c.adversary,
                                   kGoldenSeed ^ 0x6164766572736172ULL);
  nn::ObservationFilter agent_filter(obs, c.agent.observation_clip),
      adversary_filter(obs, c.adversary.observation_clip), actor_filter(obs, 10.0),
      actor_adversary_filter(obs, 10.0);
  algorithms::RewardScaler agent_scaler(c.agent.gamma), adversary_scaler(c.adversary.gamma);
  algorithms::RolloutCollector collector(env, actor_filter, 10.0);
  Rng actor_rng(kGoldenSeed + 1), perturb_rng(kGoldenSeed + 2);
  const algorithms::AtlaSchedule schedule(kGoldenIterations, c.agent_iterations,
                                          c.adversary_iterations);
  for (long phase = 0; phase < schedule.phases(); ++phase) {
    const algorithms::AtlaRole role = schedule.role(phase);
    const double progress = schedule.progress(phase);
    const double step = 1.0 / static_cast<double>(schedule.total(role));
    if (role == algorithms::AtlaRole::kAgent) {
      const algorithms::Perturbation perturb = algorithms::sampled_adversary_perturbation(
          adversary.policy(), &adversary_filter, c.eps, 10.0f, perturb_rng);
      algorithms::StepChunk chunk =
          collector.collect_steps(agent.policy(), agent.value_function(),
                                  c.agent.steps_per_iteration / 2, actor_rng, &perturb);
      // The actor's chunks alternate between the roles: each role's segment does not continue
      // its last one, and the learner restarts that role's reward filter streams.
      if (phase >= 2) agent_scaler.forget(algorithms::StreamId{1, 77}.group());
      golden_ppo_update(agent, agent_filter, agent_scaler, c.agent, std::move(chunk), progress,
                        step);
    } else {
      auto victim = std::make_shared<algorithms::PolicySnapshot>();
      victim->algorithm = "ppo";
      victim->policy.network = agent.policy().mean;
      victim->policy.log_std = agent.policy().log_std;
      victim->policy.observation_filter = agent_filter;
      victim->policy.observation_filter->set_frozen(true);
      envs::VectorEnv mdp(algorithms::adversary_factory(kGoldenTask, victim, c.eps, false), 2,
                          kGoldenSeed + static_cast<uint64_t>(phase), 1);
      algorithms::RolloutCollector adversary_collector(mdp, actor_adversary_filter, 10.0);
      algorithms::StepChunk chunk = adversary_collector.collect_steps(
          adversary.policy(), adversary.value_function(), c.agent.steps_per_iteration / 2,
          actor_rng);
      if (phase >= 2) adversary_scaler.forget(algorithms::StreamId{1, 77}.group());
      golden_ppo_update(adversary, adversary_filter, adversary_scaler, c.adversary,
                        std::move(chunk), progress, step);
    }
  }
  ParameterHash h;
  h.add(agent.policy().mean);
  h.add(agent.policy().log_std);
  h.add(agent.value_function());
  h.add(adversary.policy().mean);
  h.add(adversary.policy().log_std);
  h.add(adversary.value_function());
  return h.value();
}

// An off-policy family on `task`: one actor stepping whole chunks of 2 x 16 steps, the learner
// updating while the rate limiter allows, as the node's update loop does between chunks.
inline uint64_t golden_off_policy_direct(const std::string& family, const std::string& task,
                                         const std::string& yaml) {
  const ConfigNode node = ConfigNode::from_string(yaml, "golden");
  envs::VectorEnv env(task, 2, kGoldenSeed, 1);
  auto algorithm = algorithms::make_off_policy_algorithm(
      family, &node, algorithms::OffPolicyTask::of(env.env(0)), kGoldenSeed);
  const algorithms::OffPolicySettings o = algorithm->settings();
  algorithms::ReplayBuffer replay(o.replay_capacity, env.observation_size(), env.action_size());
  std::unique_ptr<algorithms::PrioritizedSampler> priorities;
  if (o.prioritized)
    priorities = std::make_unique<algorithms::PrioritizedSampler>(o.replay_capacity, o.per_alpha);
  algorithms::RateLimiter limiter({o.updates_per_step, o.warmup_steps, o.rate_slack});
  Rng sample_rng(kGoldenSeed * 7919 + 17), actor_rng(kGoldenSeed + 1);
  algorithms::DeterministicCollector collector(env);
  while (limiter.steps() < o.total_steps) {
    const algorithms::PolicySnapshot s = algorithm->snapshot(limiter.steps());
    const bool warmup = limiter.steps() < o.warmup_steps;
    if (s.adv_ratio > 0 && s.adv_eps > 0)
      collector.set_adversarial_behaviour(s.adv_ratio, s.adv_eps, s.adv_steps);
    const algorithms::StepChunk chunk = collector.collect_steps(
        s.policy.network, s.policy.log_std.empty() && s.value ? &s.exploration : nullptr, warmup,
        16, actor_rng, nullptr, s.epsilon);
    algorithms::add_transitions(replay, chunk, o.bootstrap_truncated, priorities.get());
    limiter.record_steps(static_cast<int64_t>(chunk.steps) * chunk.envs);
    while (limiter.can_update()) {
      const int64_t steps = limiter.steps();
      algorithms::TransitionBatch batch;
      nn::Matrix weights;
      if (priorities) {
        batch = replay.gather(priorities->sample(o.batch_size, replay.size(), sample_rng));
        const std::vector<float> w =
            priorities->weights(batch.indices, algorithm->per_beta(steps), replay.size());
        weights = Eigen::Map<const nn::Matrix>(w.data(), static_cast<Eigen::Index>(w.size()), 1);
      } else {
        batch = replay.sample(o.batch_size, sample_rng);
      }
      const algorithms::OffPolicyStats stats = algorithm->update(batch, weights, steps);
      if (priorities && !stats.priorities.empty()) priorities->update(batch.indices, stats.priorities);
      limiter.record_update();
    }
  }
  ParameterHash h;
  for (const auto& [name, net] : algorithm->networks()) h.add(*net);
  return h.value();
}

}  // namespace sa_rl::test
