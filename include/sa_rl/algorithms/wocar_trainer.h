#pragma once

// wocar_ppo: the on-policy trainer of WocaR-PPO (algorithms/wocar.h): one PPO policy (PpoRole,
// with SA-PPO's regularizer when the config sets one, as the reference's configs do) and its
// worst-attack action value, updated before the policy each iteration. No ROS.

#include <memory>
#include <string>

#include "sa_rl/algorithms/ppo_trainer.h"
#include "sa_rl/algorithms/wocar.h"

namespace sa_rl::algorithms {

class WocarTrainer final : public GaussianTrainer {
 public:
  WocarTrainer(const TrainerSetup& setup, const WocarConfig& config, TaskSizes task);

  std::string describe() const override;
  PolicySnapshot snapshot() const override { return snapshot_of(role_); }
  TrainerState checkpoint() const override;
  void restore(const TrainerState& state) override;
  long steps_per_iteration() const override { return config_.steps_per_iteration; }
  long iterations() const override { return iterations_; }
  int rollout_action_size() const override { return action_size_; }
  IterationResult train(std::vector<OnPolicyIteration::Segment> segments) override;

  const WorstQLearner& worst_q() const { return worst_q_; }

 private:
  WocarConfig config_;
  long iterations_;
  int action_size_;
  PpoRole role_;
  WorstQLearner worst_q_;
  nlohmann::json training_attack_;  // null, or the actors' attack while training (recorded)
};

// The registry's factory: WocarConfig from setup.config (the built-in defaults otherwise).
std::unique_ptr<Trainer> make_wocar_trainer(const TrainerSetup& setup);

}  // namespace sa_rl::algorithms
