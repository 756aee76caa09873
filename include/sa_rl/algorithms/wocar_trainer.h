#pragma once

// wocar_ppo: the on-policy trainer of WocaR-PPO (algorithms/wocar.h): one PPO policy (PpoRole,
// with SA-PPO's regularizer when the config sets one, as the reference's configs do) and its
// worst-attack action value, updated before the policy each iteration. No ROS.

#include <memory>
#include <string>

#include "sa_rl/algorithms/ppo_trainer.h"
#include "sa_rl/algorithms/wocar.h"

namespace sa_rl::algorithms {

class WocarTrainer final : public SinglePolicyTrainer<PpoRole> {
 public:
  WocarTrainer(const TrainerSetup& setup, const WocarConfig& config, TaskSizes task);

  std::string describe() const override;
  IterationResult train(std::vector<OnPolicyIteration::Segment> segments) override;

  const WorstQLearner& worst_q() const { return worst_q_; }

 private:
  // The worst-Q network, its target, optimizer and random stream.
  void capture_extra(TrainerState& s) const override;
  void restore_extra(const TrainerState& s) override;

  WocarConfig config_;
  WorstQLearner worst_q_;
};

// The registry's factory: WocarConfig from setup.config (the built-in defaults otherwise).
std::unique_ptr<Trainer> make_wocar_trainer(const TrainerSetup& setup);

}  // namespace sa_rl::algorithms
