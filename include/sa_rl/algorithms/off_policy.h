#pragma once

// The off-policy family's algorithm interface: an update over replayed transitions, implemented
// for DDPG/SA-DDPG and DQN/SA-DQN in off_policy.cpp over their learners (ddpg.h, dqn.h), and the
// transitions taken from streamed chunks. OffPolicyTrainer (trainer.h) hosts one; the actors'
// side is collectors.h. No ROS.

#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "sa_rl/algorithms/experience.h"
#include "sa_rl/algorithms/exploration.h"
#include "sa_rl/algorithms/off_policy_keys.h"
#include "sa_rl/algorithms/policy.h"
#include "sa_rl/algorithms/prioritized_replay.h"
#include "sa_rl/algorithms/replay_buffer.h"
#include "sa_rl/common/config.h"
#include "sa_rl/common/rng.h"
#include "sa_rl/envs/env.h"
#include "sa_rl/nn/optimizer.h"

namespace sa_rl::algorithms {

// What the learner's loop needs to know about an off-policy algorithm.
// The shared config part as the algorithm's config set it, and what the loop needs besides.
struct OffPolicySettings : OffPolicyConfig {
  OuOptions exploration;  // continuous actions
  bool discrete = false;  // a Q network over discrete actions (DQN); else a deterministic actor
  // Prioritized replay (DQN): sampling by priority^alpha, importance weights at per_beta().
  bool prioritized = false;
  double per_alpha = 0.5;
  // Model selection: a model counts as best only from best_from_steps on (the step at which a
  // regularized run's eps reaches its target).
  int64_t best_from_steps = 0;
};

struct OffPolicyStats {
  double actor_loss = 0, critic_loss = 0, q_mean = 0;  // DQN: critic_loss is the TD loss
  double regularizer = 0, robust_eps = 0, regularizer_seconds = 0;
  std::vector<double> priorities;  // prioritized replay: the batch's new priorities
};

// The task an off-policy algorithm is built for.
struct OffPolicyTask {
  int observation_size = 0, action_size = 0;
  int num_actions = 0;     // discrete tasks (DQN); 0: continuous (DDPG)
  envs::ImageShape image;  // image observations (the DQN conv network)
  static OffPolicyTask of(const envs::Env& env);
};

class OffPolicyAlgorithm {
 public:
  virtual ~OffPolicyAlgorithm() = default;
  // ddpg, sa_ddpg_sgld, sa_ddpg_convex, dqn, sa_dqn_convex, sa_dqn_pgd, adv_dqn
  virtual const std::string& name() const = 0;
  virtual const OffPolicySettings& settings() const = 0;
  // One update on a sampled batch (`weights`: prioritized replay's importance weights, batch x 1,
  // or empty); `env_steps` drives the schedules.
  virtual OffPolicyStats update(const TransitionBatch& batch, const nn::Matrix& weights,
                                int64_t env_steps) = 0;
  virtual double per_beta(int64_t /*env_steps*/) const { return 1.0; }
  // The policy as published (the caller sets version and warmup), its exploration at env_steps.
  virtual PolicySnapshot snapshot(int64_t env_steps) const = 0;
  // What a checkpoint holds, by file stem: the networks (the snapshot's are "policy" and
  // "value") and the optimizers.
  virtual std::vector<std::pair<std::string, const nn::Network*>> networks() const = 0;
  // Replaces them all, continuing after `updates` updates (DQN's target copy schedule); throws
  // InputError if one is missing or of another shape.
  virtual void restore(const std::map<std::string, nn::Network>& networks, int64_t updates) = 0;
  virtual std::vector<std::pair<std::string, nn::Adam*>> optimizers() = 0;
  // The update's random stream (checkpoints: a resumed run draws what the whole one would).
  virtual Rng& rng() = 0;
};

// The off-policy algorithm named `family`, configured by `config`: "ddpg" / "sa_ddpg" (keys of
// DdpgConfig, continuous tasks), "dqn" / "sa_dqn" (keys of DqnConfig, discrete tasks; dqn covers
// the adversarial-training baseline, adv_train_ratio > 0). Throws InputError naming the key for a
// bad config, for a family that does not match the config's regularizer (sa_* needs one, the
// others must have none), and for a family that does not fit the task's action space.
std::unique_ptr<OffPolicyAlgorithm> make_off_policy_algorithm(const std::string& family,
                                                              const ConfigNode* config,
                                                              const OffPolicyTask& task,
                                                              uint64_t seed);
// Continuous tasks of these sizes.
std::unique_ptr<OffPolicyAlgorithm> make_off_policy_algorithm(const std::string& family,
                                                              const ConfigNode* config,
                                                              int observation_size, int action_size,
                                                              uint64_t seed);
bool is_off_policy_family(const std::string& family);

// The chunk's transitions into the buffer: (raw s, a, r, s', done) with done = terminated, or
// also truncated unless bootstrap_truncated (the reference stores time limits as terminal).
// Throws InputError if the chunk has no next observations. `sampler`, if given, gives every
// slot written the largest priority so far.
void add_transitions(ReplayBuffer& buffer, const StepChunk& chunk, bool bootstrap_truncated,
                     PrioritizedSampler* sampler = nullptr);

}  // namespace sa_rl::algorithms
