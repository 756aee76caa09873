#pragma once

// ppo_lstm and sa_ppo_lstm: PPO with a recurrent Gaussian policy and a recurrent value
// (algorithms/recurrent_ppo.h), as the ATLA reference's vanilla_ppo_lstm trains them. The
// actors carry each env copy's LSTM states and record them per chunk; the iteration's chunks
// become sequences (make_sequence_batch) after the same observation and reward filters as PPO's
// (PpoExperience). RecurrentPpoRole is one such policy under training, as PpoRole is for
// feed-forward ones; ATLA with LSTM policies is two of them (ppo_trainer.h). No ROS.

#include <nlohmann/json.hpp>
#include <string>

#include "sa_rl/algorithms/ppo_trainer.h"
#include "sa_rl/algorithms/recurrent_ppo.h"

namespace sa_rl::algorithms {

// One recurrent PPO policy under training: its learner and its experience side.
class RecurrentPpoRole {
 public:
  static constexpr PolicyKind kPolicyKind = PolicyKind::kRecurrentGaussian;

  RecurrentPpoRole(int observation_size, int action_size, const PpoConfig& config,
                   int history_length, uint64_t seed);

  // The iteration's update (as PpoRole::train): filters, sequences, one update; counters on.
  IterationResult train(std::vector<OnPolicyIteration::Segment> segments, double progress,
                        double progress_step, TrainingProgress& counters);
  // The recurrent Gaussian with its filter, as published and checkpointed.
  nn::NetworkFile policy_file() const;
  // The policy and its recurrent value function into a published snapshot.
  void publish(PolicySnapshot& s) const;
  const nn::RecurrentNetwork& value_function() const { return learner_.value_function(); }
  // policy.json, value.json (recurrent), the seven optimizers, state.json's rng, reward filter
  // and stream history into `s`; restore() reads them back into copies first (InputError naming
  // the file, changing nothing).
  void capture(TrainerState& s) const;
  void restore(const TrainerState& s, const std::string& env);
  const PpoConfig& config() const { return learner_.config(); }
  int history_length() const { return learner_.history_length(); }

 private:
  PpoSequenceLearner learner_;
  PpoExperience experience_;
  int observation_size_, action_size_;
};

class RecurrentPpoTrainer final : public SinglePolicyTrainer<RecurrentPpoRole> {
 public:
  RecurrentPpoTrainer(const TrainerSetup& setup, const RecurrentPpoConfig& config, TaskSizes task);
  std::string describe() const override;

 private:
  RecurrentPpoConfig config_;
};

// The registry's factory: ppo_lstm (regularized false) or sa_ppo_lstm (the config's regularizer
// must be sgld).
std::unique_ptr<Trainer> make_recurrent_ppo_trainer(const TrainerSetup& setup, bool regularized);

}  // namespace sa_rl::algorithms
