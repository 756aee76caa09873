#include "sa_rl/algorithms/wocar_trainer.h"

#include <sstream>

#include "sa_rl/common/error.h"

namespace sa_rl::algorithms {
namespace {

// The worst-Q learner's own random stream (its minibatch order), apart from the policy's.
constexpr uint64_t kWorstQSeedMix = 0x776f7273745f71ULL;  // "worst_q"

}  // namespace

WocarTrainer::WocarTrainer(const TrainerSetup& setup, const WocarConfig& config, TaskSizes task)
    : GaussianTrainer(setup.env, "wocar_ppo"),
      config_(config),
      iterations_(checked_iterations(setup)),
      action_size_(task.actions),
      role_(task.observations, task.actions, config, setup.seed),
      worst_q_(task.observations, task.actions, config, setup.seed ^ kWorstQSeedMix),
      training_attack_(setup.training_attack) {}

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
  const double progress = static_cast<double>(progress_.iteration) / iterations_;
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

TrainerState WocarTrainer::checkpoint() const {
  TrainerState s;
  s.state.update(common_state());
  s.state["training_attack"] = training_attack_;
  role_.capture(s);
  s.networks["worst_q"].network = worst_q_.q();
  s.networks["worst_q_target"].network = worst_q_.target();
  s.optimizers["worst_q"] = worst_q_.optimizer().state();
  s.state["worst_q_rng"] = worst_q_.rng().state();
  return s;
}

void WocarTrainer::restore(const TrainerState& s) {
  check_common_state(s);
  // Everything checked before anything changes.
  WorstQLearner worst_q = worst_q_;
  worst_q.restore(s.network("worst_q").network, s.network("worst_q_target").network);
  const nn::AdamState& adam = s.optimizer("worst_q");
  check_fits(worst_q.optimizer(), adam, s.where + "/optimizer.json: worst_q");
  worst_q.optimizer().restore(adam);
  try {
    worst_q.rng().restore(s.state.at("worst_q_rng").get<std::vector<uint64_t>>());
  } catch (const std::exception& e) {
    throw InputError(s.where + "/state.json: worst_q_rng: " + e.what());
  }
  role_.restore(s, env_);
  worst_q_ = std::move(worst_q);
  progress_ = {s.unsigned_field("version"), s.unsigned_field("iteration"),
               s.unsigned_field("env_steps")};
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
