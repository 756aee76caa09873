#pragma once

// The trainer interface and the algorithm registry (docs/architecture.md, "Adding an
// algorithm"), in the pattern of stable-baselines3's BaseAlgorithm / OnPolicyAlgorithm /
// OffPolicyAlgorithm: what every algorithm shares (its name, policy kind, snapshot, checkpoint
// and counters) is declared once in Trainer; the on-policy family trains on whole iterations of
// granted steps, the off-policy family on replayed transitions under a rate limiter. The learner
// node hosts any registered trainer through these interfaces alone. No ROS.

#include <cstdint>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "sa_rl/algorithms/adversary_mdp.h"
#include "sa_rl/algorithms/off_policy.h"
#include "sa_rl/algorithms/on_policy_iteration.h"
#include "sa_rl/algorithms/policy.h"
#include "sa_rl/algorithms/prioritized_replay.h"
#include "sa_rl/algorithms/rate_limiter.h"
#include "sa_rl/algorithms/replay_buffer.h"
#include "sa_rl/algorithms/trainer_state.h"
#include "sa_rl/algorithms/training_report.h"
#include "sa_rl/common/config.h"

namespace sa_rl::algorithms {

enum class Family { kOnPolicy, kOffPolicy };
const char* family_name(Family f);  // "on-policy", "off-policy"

// What a trainer is built from: the learner node's parameters (or a test's).
struct TrainerSetup {
  std::string env = "InvertedPendulum-v2";
  std::optional<ConfigNode> config;  // none: the built-in reference settings
  uint64_t seed = 0;
  long iterations = 100;         // on-policy: the run's iterations (ATLA: rounds)
  long steps_per_iteration = 0;  // on-policy: 0 = the config's
  int64_t total_steps = 0;       // off-policy: 0 = the config's
  AdversaryTask victim;          // victim set: train the victim's adversary (ppo only)
  nlohmann::json training_attack;  // null, or the actors' attack while training (recorded)
  // "(built-in defaults)" or the config file: how messages name the config.
  std::string config_name() const { return config ? config->file() : "(built-in defaults)"; }
};

// The counters every trainer keeps (state.json's version, iteration, env_steps).
struct TrainingProgress {
  uint64_t version = 0;    // published policy versions
  uint64_t iteration = 0;  // on-policy: updates done (ATLA: both policies'); off-policy: reports
  uint64_t env_steps = 0;  // env steps trained on
};

class Trainer {
 public:
  virtual ~Trainer() = default;
  virtual Family family() const = 0;
  // state.json's algorithm: ppo, sa_ppo_sgld, atla_sa_ppo_sgld, ddpg, sa_dqn_pgd, ...
  virtual const std::string& name() const = 0;
  virtual PolicyKind policy_kind() const = 0;
  // The settings worth a log line at the start.
  virtual std::string describe() const = 0;
  // The current policy as the actors get it (version and kind set).
  virtual PolicySnapshot snapshot() const = 0;
  // Everything needed to continue the run: the caller writes it (write_trainer_state) where
  // and when it likes. The trainer's own counters are in it.
  virtual TrainerState checkpoint() const = 0;
  // What checkpoint() writes, by name only (read_trainer_state's layout; no copy of the data).
  virtual TrainerState layout() const { return checkpoint(); }
  // Continues from a checkpoint read with checkpoint() as its layout. Throws InputError naming
  // the file and what does not fit, having changed nothing.
  virtual void restore(const TrainerState& state) = 0;

  const TrainingProgress& progress() const { return progress_; }
  const std::string& env() const { return env_; }

 protected:
  explicit Trainer(std::string env) : env_(std::move(env)) {}
  // state.json's common fields, and their checks on restore (the task, the algorithm).
  nlohmann::json common_state() const;
  void check_common_state(const TrainerState& s) const;
  // The counters (version, iteration, env_steps) from state.json, checked by check_common_state.
  void restore_progress(const TrainerState& s);

  TrainingProgress progress_;
  std::string env_;
};

// One iteration's result: the report's algorithm fields (losses, regularizer, role) and its
// experience (steps, episodes).
struct IterationResult {
  TrainingReport report;
  long steps = 0;
  std::string note;  // what the iteration trained, for the log ("" or e.g. " (ATLA adversary)")
};

// On-policy trainers: iterations of exactly steps_per_iteration() steps of the current version.
class OnPolicyTrainer : public Trainer {
 public:
  Family family() const override { return Family::kOnPolicy; }
  virtual long steps_per_iteration() const = 0;
  // Updates of the whole run (ATLA: both policies').
  virtual long iterations() const = 0;
  // The action size of this iteration's rollouts (ATLA's adversary: the observation size).
  virtual int rollout_action_size() const = 0;
  // One update on the iteration's segments (OnPolicyIteration::take_segments: each a run of
  // consecutive chunks of one actor process, in stream order); moves the counters on.
  virtual IterationResult train(std::vector<OnPolicyIteration::Segment> segments) = 0;
  bool done() const { return progress_.iteration >= static_cast<uint64_t>(iterations()); }

 protected:
  using Trainer::Trainer;
};

// What the off-policy trainer's update takes from the buffer (sampled under the caller's lock).
struct ReplaySample {
  TransitionBatch batch;
  nn::Matrix weights;   // prioritized replay's importance weights (batch x 1), else empty
  int64_t steps = 0;    // the limiter's steps when sampled: the schedules' clock
  uint64_t inserted = 0;  // the buffer's insertions then: which slots were overwritten since
};

// Model selection (the references' model_best): deterministic episodes every eval_every env
// steps; the best mean from best_from_steps on is the run's model.
struct ModelSelection {
  double best_mean = -std::numeric_limits<double>::infinity();
  uint64_t best_version = 0, best_steps = 0;
  int64_t next_eval_steps = 0;
  bool has_best() const { return std::isfinite(best_mean); }
};

// The off-policy family (SB3's OffPolicyAlgorithm): the replay buffer (prioritized where the
// algorithm says), the rate limiter and the model selection, shared by every OffPolicyAlgorithm
// (DDPG's, DQN's). Not thread-safe but for the networks: learn() may run on another thread
// beside snapshot() and checkpoint(); everything else is the caller's to serialize.
class OffPolicyTrainer final : public Trainer {
 public:
  OffPolicyTrainer(const std::string& env, std::unique_ptr<OffPolicyAlgorithm> algorithm,
                   int observation_size, int action_size, int64_t total_steps, uint64_t seed);

  Family family() const override { return Family::kOffPolicy; }
  const std::string& name() const override { return algorithm_->name(); }
  PolicyKind policy_kind() const override;
  std::string describe() const override;
  PolicySnapshot snapshot() const override;
  TrainerState checkpoint() const override;
  TrainerState layout() const override;
  void restore(const TrainerState& state) override;

  const OffPolicySettings& settings() const { return algorithm_->settings(); }
  int64_t total_steps() const { return total_steps_; }
  const RateLimiter& limiter() const { return limiter_; }
  const ReplayBuffer& replay() const { return replay_; }
  bool warming_up() const { return limiter_.steps() < settings().warmup_steps; }

  // A chunk's transitions into the buffer; throws InputError (nothing counted) if it has none.
  // True if it ended the warm-up (news for the actors: a new version to publish).
  bool add(const StepChunk& chunk);
  bool can_update() const { return limiter_.can_update(); }
  // Every step is in and every update it allows is done.
  bool finished() const {
    return !can_update() && static_cast<int64_t>(progress_.env_steps) >= total_steps_;
  }
  // One update in three parts, so that the caller holds its lock around the buffer only:
  // sample (under it), learn (without it; the networks are locked here), finish (under it:
  // the priorities of slots not overwritten meanwhile, the limiter's count).
  ReplaySample sample();
  OffPolicyStats learn(const ReplaySample& sample);
  void finish(const ReplaySample& sample, const OffPolicyStats& stats);
  // A published version (the caller publishes it).
  void next_version() { ++progress_.version; }
  void count_report() { progress_.iteration = progress_.version; }

  ModelSelection& selection() { return selection_; }
  const ModelSelection& selection() const { return selection_; }
  // An evaluation is due at the limiter's steps (and moves next_eval_steps on if so).
  bool evaluation_due();

 private:
  std::unique_ptr<OffPolicyAlgorithm> algorithm_;
  mutable std::mutex networks_mutex_;  // learn() against snapshot() and checkpoint()
  int observation_size_, action_size_;
  int64_t total_steps_;
  ReplayBuffer replay_;
  std::unique_ptr<PrioritizedSampler> priorities_;
  RateLimiter limiter_;
  Rng sample_rng_;
  ModelSelection selection_;
};

// ---- the registry ------------------------------------------------------------------------

struct AlgorithmInfo {
  std::string name;  // the learner's ~algorithm and train.launch's algo:=
  Family family;
  PolicyKind policy_kind;
  std::string config_dir;  // config/<config_dir>/<task>.yaml holds its per-task settings
  std::string summary;     // one line for listings
  // The names its trainers give their runs (state.json "algorithm"): ppo for ppo; sa_ppo_sgld
  // and sa_ppo_convex for sa_ppo (the regularizer the config chose); ...
  std::vector<std::string> trained_names;
  // Reads the config and builds the trainer; InputError naming the key for a bad setting.
  std::function<std::unique_ptr<Trainer>(const TrainerSetup&)> make;
};

// Every algorithm, in listing order. Adding one: its own files and one entry here
// (src/algorithms/trainer_registry.cpp).
const std::vector<AlgorithmInfo>& trainer_registry();
// The entry named `name`; InputError "<where>: unknown algorithm 'x' (expected a, b or c)".
const AlgorithmInfo& find_algorithm(const std::string& name, const std::string& where);
// The registry's names joined as "a, b or c".
std::string algorithm_names();
// What a checkpoint's algorithm (state.json "algorithm": a trainer's name such as
// sa_ppo_sgld) says of its policy: the kind of the registered algorithm it belongs to.
// InputError naming `where` for a name no algorithm trains.
PolicyKind policy_kind_of_trained(const std::string& trained_name, const std::string& where);

// Builds the trainer `algorithm` names (find_algorithm) for `setup`.
std::unique_ptr<Trainer> make_trainer(const std::string& algorithm, const TrainerSetup& setup);

}  // namespace sa_rl::algorithms
