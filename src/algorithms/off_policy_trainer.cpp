// The off-policy family's shared trainer: replay, prioritized sampling, the rate limiter, model
// selection and the checkpoint of them all around one OffPolicyAlgorithm (DDPG's or DQN's).

#include <sstream>

#include "sa_rl/algorithms/trainer.h"
#include "sa_rl/common/error.h"

namespace sa_rl::algorithms {

OffPolicyTrainer::OffPolicyTrainer(const std::string& env,
                                   std::unique_ptr<OffPolicyAlgorithm> algorithm,
                                   int observation_size, int action_size, int64_t total_steps,
                                   uint64_t seed)
    : Trainer(env),
      algorithm_(std::move(algorithm)),
      observation_size_(observation_size),
      action_size_(action_size),
      total_steps_(total_steps > 0 ? total_steps : algorithm_->settings().total_steps),
      replay_(algorithm_->settings().replay_capacity, observation_size, action_size),
      limiter_({algorithm_->settings().updates_per_step, algorithm_->settings().warmup_steps,
                algorithm_->settings().rate_slack}),
      sample_rng_(seed * 7919 + 17) {
  const OffPolicySettings& o = algorithm_->settings();
  if (o.prioritized)
    priorities_ = std::make_unique<PrioritizedSampler>(o.replay_capacity, o.per_alpha);
}

PolicyKind OffPolicyTrainer::policy_kind() const {
  return algorithm_->settings().discrete ? PolicyKind::kQNetwork : PolicyKind::kDeterministic;
}

std::string OffPolicyTrainer::describe() const {
  const OffPolicySettings& o = settings();
  std::ostringstream out;
  out << name() << ": " << total_steps_ << " env steps, " << o.updates_per_step
      << " updates per step after " << o.warmup_steps << " warm-up steps, batch "
      << o.batch_size << ", replay " << o.replay_capacity << " ("
      << static_cast<long>(replay_.storage_bytes() / 1e6) << " MB), policy published every "
      << o.publish_every << " updates";
  if (o.prioritized) out << ", prioritized (alpha " << o.per_alpha << ")";
  return out.str();
}

PolicySnapshot OffPolicyTrainer::snapshot() const {
  std::lock_guard<std::mutex> lock(networks_mutex_);
  PolicySnapshot s = algorithm_->snapshot(limiter_.steps());
  s.version = progress_.version;
  s.kind = policy_kind();
  s.warmup = warming_up();
  return s;
}

bool OffPolicyTrainer::add(const StepChunk& chunk) {
  add_transitions(replay_, chunk, settings().bootstrap_truncated, priorities_.get());
  const int64_t steps = static_cast<int64_t>(chunk.steps) * chunk.envs;
  const bool was_warming_up = warming_up();
  limiter_.record_steps(steps);
  progress_.env_steps += static_cast<uint64_t>(steps);
  return was_warming_up && !warming_up();
}

ReplaySample OffPolicyTrainer::sample() {
  ReplaySample s;
  s.steps = limiter_.steps();
  s.inserted = replay_.inserted();
  const int batch = settings().batch_size;
  if (priorities_) {
    s.batch = replay_.gather(priorities_->sample(batch, replay_.size(), sample_rng_));
    const std::vector<float> w =
        priorities_->weights(s.batch.indices, algorithm_->per_beta(s.steps), replay_.size());
    s.weights = Eigen::Map<const nn::Matrix>(w.data(), static_cast<Eigen::Index>(w.size()), 1);
  } else {
    s.batch = replay_.sample(batch, sample_rng_);
  }
  return s;
}

OffPolicyStats OffPolicyTrainer::learn(const ReplaySample& s) {
  std::lock_guard<std::mutex> lock(networks_mutex_);
  return algorithm_->update(s.batch, s.weights, s.steps);
}

void OffPolicyTrainer::finish(const ReplaySample& s, const OffPolicyStats& stats) {
  // Slots overwritten since the sample got the max priority on insertion; the update's
  // priorities are about the old transitions, so those slots keep theirs.
  if (priorities_ && !stats.priorities.empty()) {
    std::vector<int64_t> slots;
    std::vector<double> values;
    const uint64_t written = replay_.inserted() - s.inserted;
    const auto capacity = static_cast<uint64_t>(replay_.capacity());
    const uint64_t first = s.inserted % capacity;  // insertion number n writes slot n % capacity
    for (size_t k = 0; k < s.batch.indices.size(); ++k) {
      const auto slot = static_cast<uint64_t>(s.batch.indices[k]);
      const bool overwritten =
          written >= capacity || (slot + capacity - first) % capacity < written;
      if (!overwritten) {
        slots.push_back(s.batch.indices[k]);
        values.push_back(stats.priorities[k]);
      }
    }
    priorities_->update(slots, values);
  }
  limiter_.record_update();
}

bool OffPolicyTrainer::evaluation_due() {
  const OffPolicySettings& o = settings();
  const int64_t steps = limiter_.steps();
  if (o.eval_every <= 0 || steps < selection_.next_eval_steps || steps < o.warmup_steps)
    return false;
  selection_.next_eval_steps = (steps / o.eval_every + 1) * o.eval_every;
  return true;
}

TrainerState OffPolicyTrainer::checkpoint() const {
  TrainerState s;
  {
    std::lock_guard<std::mutex> lock(networks_mutex_);
    const PolicySnapshot snap = algorithm_->snapshot(limiter_.steps());
    s.networks["policy"] = snap.policy;  // with the eps and action scales the attacks use
    for (const auto& [name, net] : algorithm_->networks()) {
      if (name != "policy") s.networks[name].network = *net;
    }
    auto& algorithm = const_cast<OffPolicyAlgorithm&>(*algorithm_);
    for (const auto& [name, adam] : algorithm.optimizers()) s.optimizers[name] = adam->state();
    s.state["rng"] = {{"update", algorithm.rng().state()}, {"sample", sample_rng_.state()}};
  }
  s.files["replay.bin"] = replay_.serialize();
  if (priorities_) s.files["priorities.bin"] = priorities_->serialize();
  s.state.update(common_state());
  s.state["iteration"] = progress_.version;
  s.state["updates"] = limiter_.updates();
  s.state["limiter_steps"] = limiter_.steps();
  s.state["total_steps"] = total_steps_;
  s.state["best_eval_mean"] =
      selection_.has_best() ? nlohmann::json(selection_.best_mean) : nlohmann::json(nullptr);
  s.state["best_eval_version"] = selection_.best_version;
  s.state["best_eval_steps"] = selection_.best_steps;
  s.state["next_eval_steps"] = selection_.next_eval_steps;
  return s;
}

TrainerState OffPolicyTrainer::layout() const {
  TrainerState s;
  for (const auto& [name, net] : algorithm_->networks()) s.networks[name];
  for (const auto& [name, adam] : const_cast<OffPolicyAlgorithm&>(*algorithm_).optimizers())
    s.optimizers[name];
  s.files["replay.bin"];
  if (priorities_) s.files["priorities.bin"];
  return s;
}

void OffPolicyTrainer::restore(const TrainerState& s) {
  // Everything is read and checked before anything is changed: a bad checkpoint loses nothing.
  check_common_state(s);
  const int64_t updates = s.integer_field("updates");
  const int64_t limiter_steps = s.integer_field("limiter_steps");
  std::map<std::string, nn::Network> networks;
  for (const auto& [name, net] : algorithm_->networks()) networks[name] = s.network(name).network;
  ReplayBuffer replay = ReplayBuffer::deserialize(s.file("replay.bin"), observation_size_,
                                                  action_size_, s.where + "/replay.bin");
  if (replay.capacity() != replay_.capacity())
    throw InputError(s.where + "/replay.bin: capacity " + std::to_string(replay.capacity()) +
                     ", the config's is " + std::to_string(replay_.capacity()));
  std::optional<PrioritizedSampler> priorities;
  if (priorities_)
    priorities = PrioritizedSampler::deserialize(s.file("priorities.bin"), replay_.capacity(),
                                                 s.where + "/priorities.bin");
  // The random streams (absent in checkpoints from before they were kept: drawn anew).
  std::optional<Rng> update_rng, sample_rng;
  if (s.state.contains("rng")) {
    try {
      update_rng.emplace();
      update_rng->restore(s.state["rng"].at("update").get<std::vector<uint64_t>>());
      sample_rng.emplace();
      sample_rng->restore(s.state["rng"].at("sample").get<std::vector<uint64_t>>());
    } catch (const std::exception& e) {
      throw InputError(s.where + "/state.json: rng: " + e.what());
    }
  }
  std::lock_guard<std::mutex> lock(networks_mutex_);
  const NamedOptimizers optimizers = algorithm_->optimizers();
  check_optimizers(s, optimizers);  // before the networks change, restored after them
  algorithm_->restore(networks, updates);  // checks the shapes before replacing anything
  if (update_rng) algorithm_->rng() = *update_rng;
  if (sample_rng) sample_rng_ = *sample_rng;
  restore_optimizers(s, optimizers);
  replay_ = std::move(replay);
  if (priorities) *priorities_ = std::move(*priorities);
  limiter_.restore(limiter_steps, updates);
  progress_ = {s.unsigned_field("version"), s.unsigned_field("version"),
               s.unsigned_field("env_steps")};
  selection_ = ModelSelection{};
  if (s.state.contains("best_eval_mean") && s.state["best_eval_mean"].is_number()) {
    selection_.best_mean = s.state["best_eval_mean"].get<double>();
    selection_.best_version = s.state.value("best_eval_version", uint64_t{0});
    selection_.best_steps = s.state.value("best_eval_steps", uint64_t{0});
  }
  selection_.next_eval_steps = s.state.value("next_eval_steps", int64_t{0});
}

}  // namespace sa_rl::algorithms
