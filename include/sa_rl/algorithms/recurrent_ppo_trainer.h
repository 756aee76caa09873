#pragma once

// ppo_lstm and sa_ppo_lstm: PPO with a recurrent Gaussian policy and a recurrent value
// (algorithms/recurrent_ppo.h), as the ATLA reference's vanilla_ppo_lstm trains them. The
// actors carry each env copy's LSTM states and record them per chunk; the iteration's chunks
// become sequences (make_sequence_batch) after the same observation and reward filters as PPO's
// (PpoExperience). No ROS.

#include <nlohmann/json.hpp>
#include <string>

#include "sa_rl/algorithms/ppo_trainer.h"
#include "sa_rl/algorithms/recurrent_ppo.h"

namespace sa_rl::algorithms {

class RecurrentPpoTrainer final : public OnPolicyTrainer {
 public:
  RecurrentPpoTrainer(const TrainerSetup& setup, const RecurrentPpoConfig& config, TaskSizes task);

  const std::string& name() const override { return name_; }
  PolicyKind policy_kind() const override { return PolicyKind::kRecurrentGaussian; }
  std::string describe() const override;
  PolicySnapshot snapshot() const override;
  TrainerState checkpoint() const override;
  void restore(const TrainerState& state) override;
  long steps_per_iteration() const override { return config_.steps_per_iteration; }
  long iterations() const override { return iterations_; }
  int rollout_action_size() const override { return action_size_; }
  IterationResult train(std::vector<OnPolicyIteration::Segment> segments) override;

  const PpoSequenceLearner& learner() const { return learner_; }

 private:
  nn::NetworkFile policy_file() const;

  std::string name_;
  RecurrentPpoConfig config_;
  long iterations_;
  int observation_size_, action_size_;
  PpoSequenceLearner learner_;
  PpoExperience experience_;
};

// The registry's factory: ppo_lstm (regularized false) or sa_ppo_lstm (the config's regularizer
// must be sgld).
std::unique_ptr<Trainer> make_recurrent_ppo_trainer(const TrainerSetup& setup, bool regularized);

}  // namespace sa_rl::algorithms
