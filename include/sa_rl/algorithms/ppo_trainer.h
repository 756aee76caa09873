#pragma once

// The on-policy trainers: PPO and SA-PPO (one policy; with ~victim, the adversary of a fixed
// victim on its adversary MDP), and ATLA (two policies, the agent and its learned adversary,
// trained in alternation: algorithms/atla.h). Both are built of roles: PpoRole is one PPO policy
// with its observation filter, reward filter and the actors' stream history (RecurrentPpoRole,
// recurrent_ppo_trainer.h, the same for an LSTM policy). SinglePolicyTrainer is what the
// one-policy trainers (PPO, recurrent PPO, WocaR-PPO) share over their role. No ROS.

#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>

#include "sa_rl/algorithms/atla.h"
#include "sa_rl/algorithms/ppo.h"
#include "sa_rl/algorithms/trainer.h"

namespace sa_rl::algorithms {

// The observation and action sizes of the setup's task (its adversary MDP with ~victim).
struct TaskSizes {
  int observations = 0, actions = 0;
  static TaskSizes of(const TrainerSetup& setup);
};

// What a PPO-based trainer adds to PpoRole's iteration (WocaR-PPO's worst-Q update), each
// optional: `segment` sees each segment's chunks once their rewards are filtered, `batch` the
// iteration's batch before the PPO update (it may set the batch's advantage_bonus).
struct PpoIterationHooks {
  std::function<void(const std::vector<StepChunk>& chunks)> segment;
  std::function<void(PpoBatch& batch)> batch;
};

// What an on-policy iteration's segments held (its report's experience fields).
struct IterationTally {
  long steps = 0;
  double returns = 0;
  unsigned episodes = 0;
  std::set<StreamId> streams;
  // The report's counters and experience moved on by one update: rep's iteration, version,
  // env steps, mean return, episodes and actors.
  void finish(TrainingProgress& counters, TrainingReport& rep) const;
};

// The experience side of a PPO policy, shared by feed-forward and recurrent learners: the
// observation filter, the reward filter and the actors' stream history. take() filters a
// segment's chunks in place, in stream order then chunk order (deterministic), restarting the
// reward filter's trajectories where a stream's chunks do not continue its last segment.
class PpoExperience {
 public:
  PpoExperience(int observation_size, const PpoConfig& config);
  // The segment's chunks as the learner's batch takes them (filtered), counted into `tally`.
  std::vector<const StepChunk*> take(OnPolicyIteration::Segment& segment, const PpoConfig& config,
                                     IterationTally& tally);
  const nn::ObservationFilter& filter() const { return filter_; }
  // state.json's reward_scaler and stream_sequences into `s`.
  void capture(TrainerState& s) const;
  // The same read back (and the filter from the checkpoint's policy file), checked into a copy
  // first; InputError naming the file, changing nothing.
  void restore(const TrainerState& s, const nn::NetworkFile& policy);

 private:
  nn::ObservationFilter filter_;
  RewardScaler reward_scaler_;
  std::map<StreamId, uint64_t> last_sequence_;  // of each stream's last segment trained on
};

// The report's algorithm fields from a PPO update's statistics.
void report_update(const PpoStats& stats, TrainingReport& rep);

// One PPO policy under training.
class PpoRole {
 public:
  static constexpr PolicyKind kPolicyKind = PolicyKind::kGaussian;

  PpoRole(int observation_size, int action_size, const PpoConfig& config, uint64_t seed);

  // The iteration's update: per segment the observation filter and reward filter (restarted
  // where a stream's chunks do not continue its last segment), GAE, then one PPO update; the
  // counters move on and the report says what it did.
  IterationResult train(std::vector<OnPolicyIteration::Segment> segments, double progress,
                        double progress_step, TrainingProgress& counters,
                        const PpoIterationHooks* hooks = nullptr);

  // The Gaussian with its filter, as published and checkpointed.
  nn::NetworkFile policy_file() const;
  // The policy and its value function into a published snapshot.
  void publish(PolicySnapshot& s) const;
  // policy.json, value.json, optimizer.json and state.json's reward_scaler into `s`.
  void capture(TrainerState& s) const;
  // The same read back from `s` into a copy first: throws InputError, changing nothing, if it
  // does not fit (the task's sizes, the optimizers').
  void restore(const TrainerState& s, const std::string& env);
  // The layout capture() writes (for read_trainer_state).
  static void add_layout(TrainerState& layout);

  const PpoLearner& learner() const { return learner_; }
  const nn::Network& value_function() const { return learner_.value_function(); }
  const PpoConfig& config() const { return learner_.config(); }
  const nn::ObservationFilter& filter() const { return experience_.filter(); }

 private:
  PpoLearner learner_;
  PpoExperience experience_;
  int observation_size_, action_size_;
};

// What the one-policy on-policy trainers share over their Role (PpoRole, RecurrentPpoRole): the
// run's name and iterations, the snapshot, the checkpoint (state.json's common fields and
// training attack, the role's files, and what the trainer adds) and its restore, and the plain
// iteration (one update of the role; WocaR-PPO's adds its worst-Q update).
template <class Role>
class SinglePolicyTrainer : public OnPolicyTrainer {
 public:
  const std::string& name() const override { return name_; }
  PolicyKind policy_kind() const override { return Role::kPolicyKind; }
  PolicySnapshot snapshot() const override;
  TrainerState checkpoint() const final;
  void restore(const TrainerState& state) final;
  long steps_per_iteration() const override { return role_.config().steps_per_iteration; }
  long iterations() const override { return iterations_; }
  int rollout_action_size() const override { return action_size_; }
  IterationResult train(std::vector<OnPolicyIteration::Segment> segments) override;

 protected:
  SinglePolicyTrainer(const TrainerSetup& setup, std::string name, int action_size, Role role);
  // The run's progress at this iteration (0 to 1), as the role's schedules take it.
  double run_fraction() const { return static_cast<double>(progress_.iteration) / iterations_; }
  // What a trainer keeps beside its role's files: written into the checkpoint, and read back
  // (restore_extra checks everything before changing anything: InputError naming the file).
  virtual void capture_extra(TrainerState&) const {}
  virtual void restore_extra(const TrainerState&) {}

  std::string name_;
  long iterations_;
  int action_size_;
  Role role_;
  nlohmann::json training_attack_;  // null, or the actors' attack while training (recorded)
};

// ppo and sa_ppo: which one the config's regularizer says (the registry checks it matches).
class PpoTrainer final : public SinglePolicyTrainer<PpoRole> {
 public:
  PpoTrainer(const TrainerSetup& setup, const PpoConfig& config, TaskSizes task);
  std::string describe() const override;

 private:
  void capture_extra(TrainerState& s) const override { s.state["adversary_of"] = adversary_of_; }
  nlohmann::json adversary_of_;
};

// atla_ppo, atla_sa_ppo and pa_atla_ppo (Role PpoRole), and atla_ppo_lstm and atla_sa_ppo_lstm
// (Role RecurrentPpoRole, recurrent_ppo_trainer.h: an LSTM agent and an LSTM adversary):
// iteration_ counts both policies' iterations ("phases"); the setup's iterations are rounds.
template <class Role>
class BasicAtlaTrainer final : public OnPolicyTrainer {
 public:
  BasicAtlaTrainer(const TrainerSetup& setup, const AtlaConfig& config, TaskSizes task);

  const std::string& name() const override { return name_; }
  PolicyKind policy_kind() const override { return Role::kPolicyKind; }
  std::string describe() const override;
  PolicySnapshot snapshot() const override;
  TrainerState checkpoint() const override;
  void restore(const TrainerState& state) override;
  long steps_per_iteration() const override { return config_.agent.steps_per_iteration; }
  long iterations() const override { return schedule_.phases(); }
  int rollout_action_size() const override;
  IterationResult train(std::vector<OnPolicyIteration::Segment> segments) override;

  // The role the current iteration trains (the agent's once the run is done).
  AtlaRole role() const;

 private:
  std::string name_;
  AtlaConfig config_;
  AtlaSchedule schedule_;
  int observation_size_, action_size_;
  Role agent_, adversary_;
};

using AtlaTrainer = BasicAtlaTrainer<PpoRole>;

// The setup's steps per iteration (0: the config's) and iterations, checked (InputError naming
// the parameter).
int checked_steps(const TrainerSetup& setup, int config_steps);
long checked_iterations(const TrainerSetup& setup);

// The registry's factories (PpoConfig / AtlaConfig from setup.config, checked against the
// algorithm: sa_* needs a regularizer, the others none).
std::unique_ptr<Trainer> make_ppo_trainer(const TrainerSetup& setup, bool regularized);
// kind: SA-RL's adversary (atla_ppo, atla_sa_ppo) or PA-AD's director (pa_atla_ppo);
// recurrent: LSTM policies (atla_ppo_lstm, atla_sa_ppo_lstm; the config's history_length, 100
// if it gives none).
std::unique_ptr<Trainer> make_atla_trainer(const TrainerSetup& setup, bool regularized,
                                           AdversaryKind kind = AdversaryKind::kState,
                                           bool recurrent = false);

}  // namespace sa_rl::algorithms
