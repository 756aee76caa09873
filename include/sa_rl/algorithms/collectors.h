#pragma once

// The actors' side of training and evaluation: stepping vectorized env copies with a policy into
// StepChunks. RolloutCollector acts with a Gaussian policy over normalized observations (PPO),
// DeterministicCollector with a deterministic actor or a greedy Q network over raw observations
// (DDPG, DQN). No ROS: the actor and evaluator nodes call these.

#include <cstdint>
#include <string>
#include <vector>

#include "sa_rl/algorithms/experience.h"
#include "sa_rl/algorithms/exploration.h"
#include "sa_rl/algorithms/ppo.h"
#include "sa_rl/algorithms/recurrent_ppo.h"
#include "sa_rl/envs/vector_env.h"
#include "sa_rl/nn/network.h"
#include "sa_rl/nn/observation_filter.h"

namespace sa_rl::algorithms {

// Steps a vectorized env with a Gaussian policy, normalizing observations with `filter`
// (updating it).
class RolloutCollector {
 public:
  RolloutCollector(envs::VectorEnv& env, nn::ObservationFilter& filter, double reward_clip);

  // steps_per_env steps of every env copy; the observations go through `perturb` if given.
  StepChunk collect_steps(const GaussianPolicy& policy, const nn::Network& value, int steps_per_env,
                          Rng& rng, const Perturbation* perturb = nullptr);
  // The same with a recurrent policy and value: each copy's LSTM states are carried from step
  // to step and from chunk to chunk, advanced by what the policy saw (the policy's) and by the
  // true observation (the value's), and reset to zero when the copy's episode ends; the chunk
  // records them as they were before its first step (StepChunk::policy_h, ...).
  StepChunk collect_steps(const RecurrentGaussianPolicy& policy, const nn::RecurrentNetwork& value,
                          int steps_per_env, Rng& rng, const Perturbation* perturb = nullptr);
  // A recurrent policy's and value's LSTM states now (copies x hidden; empty before the first
  // recurrent collection): inside a perturbation, the states the step about to be taken starts
  // from, which an attack on the recurrent victim needs.
  const nn::LstmState<float>& policy_state() const { return policy_state_; }
  const nn::LstmState<float>& value_state() const { return value_state_; }
  // After the filter's statistics were replaced: re-normalizes the current observations.
  void renormalize();
  // The env copies' current observations, re-expressed by the envs themselves (an adversary MDP
  // whose victim changed): taken as the current raw observations, then normalized. Before the
  // first collection (the copies are reset then) it does nothing.
  void replace_observations(const nn::Matrix& raw);
  // Act with the policy's mean instead of sampling (evaluation).
  void set_deterministic(bool deterministic) { deterministic_ = deterministic; }
  // With a perturbation, perturb only this fraction of the steps (all copies of a step
  // together), chosen from a stream of its own seeded by `seed` so that the actions drawn do
  // not depend on it: the adversarial-training baselines' attack ratio. 1 (the default): every
  // step. The chunk's `perturbed` flags say which steps were.
  void set_perturb_ratio(double ratio, uint64_t seed);
  // Record every row's simulator state in the chunks (StepChunk::simulator_states).
  void set_record_simulator_states(bool record) { record_simulator_states_ = record; }
  // collect_steps then make_ppo_batch.
  PpoBatch collect(const GaussianPolicy& policy, const nn::Network& value, int steps_per_env,
                   double gamma, double lambda, Rng& rng,
                   std::vector<envs::FinishedEpisode>* finished);

 private:
  envs::VectorEnv& env_;
  nn::ObservationFilter& filter_;
  double reward_clip_;
  nn::Matrix raw_observation_, observation_;  // current observations, raw and normalized
  bool started_ = false, deterministic_ = false, record_simulator_states_ = false;
  double perturb_ratio_ = 1.0;
  Rng perturb_schedule_{0};
  nn::LstmState<float> policy_state_, value_state_;  // recurrent policies only

  // The step loop both collect_steps share; `acting` is the policy and value with or without
  // memory (collectors.cpp).
  template <class Acting>
  StepChunk collect_with(Acting& acting, int steps_per_env, Rng& rng, const Perturbation* perturb);
};

// Returns of `episodes` deterministic episodes of `actor` (greedy for a Q network on a discrete
// task) on one copy of `env_name` (episode seeds from `seed`), one after another.
std::vector<double> evaluate_actor(const std::string& env_name, const nn::Network& actor,
                                   int episodes, uint64_t seed);

// Steps a vectorized env with a deterministic policy over raw observations: uniform random
// actions within the env's bounds (warm-up), or actor(s) plus OU noise per env copy (restarted
// when its episode ends; none when deterministic), clipped to the bounds. On a discrete task the
// actor is a Q network: the greedy action (the lowest index on ties), uniformly random with
// probability `epsilon` (epsilon-greedy), uniformly random throughout the warm-up. Chunks carry
// the next observations for replay.
class DeterministicCollector {
 public:
  explicit DeterministicCollector(envs::VectorEnv& env);
  // `noise` null: no exploration noise (evaluation).
  StepChunk collect_steps(const nn::Network& actor, const OuOptions* noise, bool random_actions,
                          int steps_per_env, Rng& rng, const Perturbation* perturb = nullptr,
                          double epsilon = 0.0);
  // The adversarial-training baseline's behaviour: per step and copy with probability `ratio`,
  // the greedy action on a PGD-perturbed observation (radius eps, `steps` steps, clipped to
  // [0, 1]); the clean observation is what the chunk stores. ratio 0: off.
  void set_adversarial_behaviour(double ratio, double eps, int steps);
  // Record every row's simulator state in the chunks (StepChunk::simulator_states).
  void set_record_simulator_states(bool record) { record_simulator_states_ = record; }

 private:
  envs::VectorEnv& env_;
  int num_actions_;
  Eigen::VectorXd low_, high_;
  nn::Matrix observation_;
  bool started_ = false, record_simulator_states_ = false;
  std::vector<OrnsteinUhlenbeck> noise_;
  OuOptions noise_options_;
  double adv_ratio_ = 0, adv_eps_ = 0;
  int adv_steps_ = 10;
};

}  // namespace sa_rl::algorithms
