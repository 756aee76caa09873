#include "sa_rl/algorithms/wocar_trainer.h"

#include <sstream>

#include "sa_rl/common/error.h"

namespace sa_rl::algorithms {
namespace {

// The worst-Q learner's own random stream (its minibatch order), apart from the policy's.
constexpr uint64_t kWorstQSeedMix = 0x776f7273745f71ULL;  // "worst_q"

}  // namespace

WocarTrainer::WocarTrainer(const TrainerSetup& setup, const WocarConfig& config, TaskSizes task)
    : SinglePolicyTrainer(setup, "wocar_ppo", task.actions,
                          PpoRole(task.observations, task.actions, config, setup.seed)),
      config_(config),
      worst_q_(task.observations, task.actions, config, setup.seed ^ kWorstQSeedMix) {}

std::string WocarTrainer::describe() const {
  std::ostringstream out;
  out << name_ << ": " << iterations_ << " iterations of " << config_.steps_per_iteration
      << " steps, " << config_.epochs << " epochs of " << config_.minibatches
      << " minibatches; worst-Q: " << config_.q_epochs << " epochs, lr " << config_.q_lr
      << ", tau " << config_.tau << ", weight " << worst_q_schedule_name(config_.weight_schedule)
      << " to " << config_.q_weight << ", worst action in the policy's IBP box at eps "
      << config_.worst_eps << " (" << config_.worst_steps << " steps)";
  if (config_.regularizer != Regularizer::kNone)
    out << "; SA regularizer " << regularizer_name(config_.regularizer) << ", kappa "
        << config_.kappa << ", robust eps " << config_.robust_eps;
  return out.str();
}

IterationResult WocarTrainer::train(std::vector<OnPolicyIteration::Segment> segments) {
  const double progress = run_fraction();
  const double weight = worst_q_weight(config_.weight_schedule, config_.q_weight,
                                       static_cast<long>(progress_.iteration), iterations_);
  std::vector<WorstQTransitions> parts;
  WorstQLearner::Stats q_stats;
  double worst_q_mean = 0;
  PpoIterationHooks hooks;
  hooks.segment = [&](const std::vector<StepChunk>& chunks) {
    std::vector<const StepChunk*> pointers;
    for (const StepChunk& c : chunks) pointers.push_back(&c);
    parts.push_back(worst_q_transitions(pointers, config_.reward_clip));
  };
  hooks.batch = [&](PpoBatch& batch) {
    // The worst-Q update with the policy before this iteration's update, then its target's
    // values at the batch's (s, a), normalized over the batch as the advantages are.
    q_stats = worst_q_.update(concatenate(parts), role_.learner().policy().mean, progress);
    const nn::Matrix q = worst_q_.target_values(batch.observations, batch.actions);
    const float mean = q.mean();
    const float stdev = std::sqrt((q.array() - mean).square().mean());
    batch.advantage_bonus =
        ((q.array() - mean) / (stdev + 1e-8f) * static_cast<float>(weight)).matrix();
    worst_q_mean = mean;
  };
  IterationResult r =
      role_.train(std::move(segments), progress, 1.0 / iterations_, progress_, &hooks);
  r.report.q_mean = worst_q_mean;
  std::ostringstream note;
  note << " (worst-Q TD loss " << q_stats.mean_loss << ", weight " << weight << ")";
  r.note = note.str();
  return r;
}

void WocarTrainer::capture_extra(TrainerState& s) const {
  s.networks["worst_q"].network = worst_q_.q();
  s.networks["worst_q_target"].network = worst_q_.target();
  s.optimizers["worst_q"] = worst_q_.optimizer().state();
  s.state["worst_q_rng"] = worst_q_.rng().state();
}

void WocarTrainer::restore_extra(const TrainerState& s) {
  WorstQLearner worst_q = worst_q_;  // checked whole before anything changes
  worst_q.restore(s.network("worst_q").network, s.network("worst_q_target").network);
  restore_optimizers(s, {{"worst_q", &worst_q.optimizer()}});
  restore_rng(s, "worst_q_rng", worst_q.rng());
  worst_q_ = std::move(worst_q);
}

std::unique_ptr<Trainer> make_wocar_trainer(const TrainerSetup& setup) {
  WocarConfig c;
  if (setup.config) c = WocarConfig::from_config(*setup.config);
  if (!setup.victim.victim.empty())
    throw InputError("~victim: the adversary trains with algorithm ppo, unattacked");
  c.steps_per_iteration = checked_steps(setup, c.steps_per_iteration);
  return std::make_unique<WocarTrainer>(setup, c, TaskSizes::of(setup));
}

}  // namespace sa_rl::algorithms
