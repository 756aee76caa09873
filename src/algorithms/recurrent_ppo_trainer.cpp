#include "sa_rl/algorithms/recurrent_ppo_trainer.h"

#include <sstream>

#include "sa_rl/common/error.h"

namespace sa_rl::algorithms {

// ---- RecurrentPpoRole ---------------------------------------------------------------------

RecurrentPpoRole::RecurrentPpoRole(int observation_size, int action_size, const PpoConfig& config,
                                   int history_length, uint64_t seed)
    : learner_(observation_size, action_size, config, history_length, seed),
      experience_(observation_size, config),
      observation_size_(observation_size),
      action_size_(action_size) {}

nn::NetworkFile RecurrentPpoRole::policy_file() const {
  nn::NetworkFile f;
  f.recurrent = learner_.policy().mean;
  f.log_std = learner_.policy().log_std;
  f.observation_filter = experience_.filter();
  return f;
}

void RecurrentPpoRole::publish(PolicySnapshot& s) const {
  s.kind = kPolicyKind;
  s.policy = policy_file();
  s.recurrent_value = learner_.value_function();
}

void RecurrentPpoRole::capture(TrainerState& s) const {
  s.networks["policy"] = policy_file();
  s.networks["value"].recurrent = learner_.value_function();
  const std::vector<const nn::Adam*> optimizers = learner_.optimizers();
  for (size_t k = 0; k < optimizers.size(); ++k)
    s.optimizers[PpoSequenceLearner::optimizer_names()[k]] = optimizers[k]->state();
  s.state["rng"] = learner_.rng().state();
  s.state["history_length"] = learner_.history_length();
  experience_.capture(s);
}

void RecurrentPpoRole::restore(const TrainerState& s, const std::string& env) {
  const nn::NetworkFile& policy = s.network("policy");
  const nn::NetworkFile& value = s.network("value");
  if (!policy.recurrent || !value.recurrent)
    throw InputError(s.where + ": policy.json and value.json must hold recurrent networks");
  if (policy.recurrent->input_size() != observation_size_ ||
      policy.recurrent->output_size() != action_size_ ||
      static_cast<int>(policy.log_std.size()) != action_size_ ||
      value.recurrent->input_size() != observation_size_ || value.recurrent->output_size() != 1)
    throw InputError(s.where + ": its networks do not fit " + env);
  // Everything into copies, checked whole before anything changes.
  PpoSequenceLearner learner = learner_;
  try {
    learner.restore({*policy.recurrent, policy.log_std}, *value.recurrent);
  } catch (const InputError& e) {
    throw InputError(s.where + ": " + e.what() + " (config hidden sizes)");
  }
  NamedOptimizers optimizers;
  const std::vector<nn::Adam*> adams = learner.optimizers();
  for (size_t k = 0; k < adams.size(); ++k)
    optimizers.emplace_back(PpoSequenceLearner::optimizer_names()[k], adams[k]);
  restore_optimizers(s, optimizers);
  restore_rng(s, "rng", learner.rng());
  PpoExperience experience = experience_;
  experience.restore(s, policy);
  learner_ = std::move(learner);
  experience_ = std::move(experience);
}

IterationResult RecurrentPpoRole::train(std::vector<OnPolicyIteration::Segment> segments,
                                        double progress, double progress_step,
                                        TrainingProgress& counters) {
  IterationTally tally;
  std::vector<std::vector<const StepChunk*>> parts;
  const PpoConfig& c = learner_.config();
  for (OnPolicyIteration::Segment& segment : segments)
    parts.push_back(experience_.take(segment, c, tally));
  SequenceBatch batch;
  try {
    batch = make_sequence_batch(parts, c.gamma, c.gae_lambda, c.reward_clip);
  } catch (const std::invalid_argument& e) {
    // Chunks from a feed-forward actor: nothing here can train on them.
    throw InputError(std::string("recurrent PPO: ") + e.what());
  }
  const PpoStats stats = learner_.update(batch, progress, progress_step);
  IterationResult r;
  r.steps = tally.steps;
  tally.finish(counters, r.report);
  report_update(stats, r.report);
  return r;
}

// ---- RecurrentPpoTrainer ------------------------------------------------------------------

RecurrentPpoTrainer::RecurrentPpoTrainer(const TrainerSetup& setup,
                                         const RecurrentPpoConfig& config, TaskSizes task)
    : SinglePolicyTrainer(setup,
                          config.regularizer == Regularizer::kNone
                              ? "ppo_lstm"
                              : std::string("sa_ppo_lstm_") + regularizer_name(config.regularizer),
                          task.actions,
                          RecurrentPpoRole(task.observations, task.actions, config,
                                           config.history_length, setup.seed)),
      config_(config) {}

std::string RecurrentPpoTrainer::describe() const {
  std::ostringstream out;
  out << name_ << ": " << iterations_ << " iterations of " << config_.steps_per_iteration
      << " steps, " << config_.epochs << " full-batch epochs over windows of "
      << config_.history_length << " steps; embedding " << config_.hidden[0] << ", LSTM "
      << config_.hidden[1];
  if (config_.regularizer != Regularizer::kNone)
    out << "; SA regularizer " << regularizer_name(config_.regularizer) << ", kappa "
        << config_.kappa << ", robust eps " << config_.robust_eps << " (" << config_.sgld_steps
        << " SGLD steps)";
  return out.str();
}

std::unique_ptr<Trainer> make_recurrent_ppo_trainer(const TrainerSetup& setup, bool regularized) {
  RecurrentPpoConfig c;
  c.hidden = {64, 64};
  if (setup.config) c = RecurrentPpoConfig::from_config(*setup.config);
  const std::string algorithm = regularized ? "sa_ppo_lstm" : "ppo_lstm";
  if (!setup.victim.victim.empty())
    throw InputError("~victim: the adversary trains with algorithm ppo, unattacked");
  if (!setup.training_attack.is_null())
    throw InputError("~training_attack: " + algorithm + " trains unattacked");
  if (regularized != (c.regularizer != Regularizer::kNone))
    throw InputError(setup.config_name() + ": regularizer: algorithm " + algorithm +
                     (regularized ? " needs sgld" : " trains without one; use sa_ppo_lstm"));
  c.steps_per_iteration = checked_steps(setup, c.steps_per_iteration);
  return std::make_unique<RecurrentPpoTrainer>(setup, c, TaskSizes::of(setup));
}

}  // namespace sa_rl::algorithms
