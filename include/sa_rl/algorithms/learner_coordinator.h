#pragma once

// The learner's whole job without ROS: a registered trainer (algorithms/trainer.h) fed by actor
// processes that come and go. A coordinator takes what the actors send (their status, their
// chunks), decides which to accept, when to update and what each actor may step, and tells its
// host (the learner node, or a test) what to publish. The node only translates messages and
// parameters (src/ros/learner.cpp).
//
// Both families share: actor liveness and restarts (ActorRegistry), the learner epoch, the
// chunks' checks (sizes, epoch, sequence numbers: a duplicate or replay is refused), a start
// gate, the checkpoints (copied under the lock, written by a BackgroundWriter), the training
// curve, save and load. Each family adds its own (learner_coordinator.cpp):
//
// - On-policy (PPO, SA-PPO, ATLA, learned adversaries): each iteration takes exactly
//   steps_per_iteration steps of the current policy version, granted to the live actors
//   (OnPolicyIteration). A dead or stalled actor's grant shrinks to what it delivered and the rest
//   is granted to the others; a joining actor shares what is still to come. The update runs on
//   the thread that delivered the last chunk.
// - Off-policy (DDPG, SA-DDPG, DQN, SA-DQN): every chunk goes to the replay; an update thread of
//   the coordinator's own updates at the rate limiter's pace and hands the actors step credits
//   (StepCredits); a dead actor's unused credit returns to the others. Model selection evaluates
//   the policy on a thread of its own every eval_every env steps and writes the best to
//   <checkpoint_dir>/best.
//
// Every public method is thread-safe (one mutex); the host's methods are called under it.

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "sa_rl/algorithms/actor_registry.h"
#include "sa_rl/algorithms/on_policy_iteration.h"
#include "sa_rl/algorithms/trainer.h"
#include "sa_rl/algorithms/training_report.h"
#include "sa_rl/common/background_writer.h"

namespace sa_rl::algorithms {

// What the coordinator tells the outside world.
class LearnerHost {
 public:
  virtual ~LearnerHost() = default;
  // A policy version to serve, with the grants of its steps (on-policy; empty off-policy or when
  // the run is over). Also called with new grants of the same version.
  virtual void publish_policy(const PolicySnapshot& policy, uint64_t learner_epoch,
                              const std::vector<Grant>& grants) = 0;
  // Off-policy: each actor process's cumulative step credit.
  virtual void publish_credits(uint64_t learner_epoch,
                               const std::vector<std::pair<StreamId, int64_t>>& credits) = 0;
  // One iteration's (on-policy) or publish_every updates' (off-policy) report.
  virtual void publish_report(const TrainingReport& report) = 0;
  // An input refused (counted by kind, logged with throttling by the host).
  virtual void reject(const std::string& kind, const std::string& why) = 0;
  // The run is complete (its last checkpoint written).
  virtual void finished() = 0;
  // The run cannot go on (an actor failed, the start gate timed out): the host exits with `code`.
  virtual void failed(int code, const std::string& why) = 0;
};

struct CoordinatorSettings {
  uint64_t learner_epoch = 0;      // this learner process's (rollouts of another are stale)
  std::string checkpoint_dir;      // "" = no checkpoints
  int checkpoint_every = 1;        // versions between checkpoints
  double actor_timeout = 2.0;      // s of silence after which an actor is dead
  double stall_timeout = 5.0;      // s without delivering what it owes: stalled (on-policy)
  // Off-policy: s between two step-credit messages at least (0: one at every change). Each goes
  // to every actor, and a change came with every chunk: with N actors the learner sent N
  // messages per chunk (bench_capacity.py's profile). A change waits at most this long.
  double credits_interval = 0.002;
  // Actors are admitted only once this says so (the node: train_stats has enough subscribers),
  // within start_timeout of the start; null: at once. start_condition names it for messages.
  std::function<bool()> ready_to_start;
  std::string start_condition;
  double start_timeout = 60.0;
  // Throws InputError naming the setting for a bad value.
  void check() const;
};

// An actor's status message.
struct ActorReport {
  StreamId stream;
  bool failed = false;
  std::string error;  // why it failed
  uint32_t envs = 0, chunk_steps = 0;
  uint64_t env_steps = 0;  // stepped so far by this process
};

// A rollout message's header (its chunk is converted by the host).
struct RolloutHeader {
  StreamId stream;
  uint64_t sequence = 0, policy_version = 0, learner_epoch = 0;
  uint32_t observation_size = 0, action_size = 0;
};

// For /diagnostics.
struct CoordinatorStatus {
  std::string algorithm;
  uint64_t iteration = 0, policy_version = 0, env_steps = 0, learner_epoch = 0;
  long received_steps = 0, unassigned_steps = 0;  // of the current on-policy iteration
  size_t live_actors = 0;
  long actor_deaths = 0, stalls = 0;
  double last_checkpoint_seconds = 0, last_checkpoint_write_seconds = 0;
  bool failed = false, done = false;
};

class LearnerCoordinator {
 public:
  using Clock = std::chrono::steady_clock;
  using Time = Clock::time_point;

  // The family's coordinator for `trainer`. Throws InputError for bad settings.
  static std::unique_ptr<LearnerCoordinator> make(std::unique_ptr<Trainer> trainer,
                                                  CoordinatorSettings settings, LearnerHost& host);
  virtual ~LearnerCoordinator();
  LearnerCoordinator(const LearnerCoordinator&) = delete;
  LearnerCoordinator& operator=(const LearnerCoordinator&) = delete;

  // Resumes from a checkpoint (before start, or on the host's load service). Everything is read
  // and checked before anything changes: InputError names what is wrong, losing nothing.
  // On-policy, a load during the run starts a new iteration of the loaded version.
  void load(const std::string& dir);
  // Publishes the first policy (and credits); off-policy: starts the update thread.
  void start();
  // Ends the update and evaluation threads; waits for the checkpoint being written. Idempotent.
  void stop();

  void on_status(const ActorReport& report, Time now);
  void on_rollout(const RolloutHeader& header, StepChunk chunk, Time now);
  // Periodically (the node: 4 Hz): the start gate's deadline, dead and stalled actors.
  void check_actors(Time now);
  // Writes a checkpoint to `dir` now (after the background write under way); its version.
  uint64_t save(const std::string& dir);

  CoordinatorStatus status() const;
  // Fixed at construction: safe from any thread.
  const std::string& algorithm() const { return algorithm_; }
  Family family() const { return family_; }
  const std::string& checkpoint_dir() const { return settings_.checkpoint_dir; }
  TrainingProgress progress() const;

 protected:
  LearnerCoordinator(std::unique_ptr<Trainer> trainer, CoordinatorSettings settings,
                     LearnerHost& host);

  // ---- what each family adds (called under mutex_) ----
  virtual void start_locked() = 0;
  virtual void stop_threads() {}  // without mutex_ held
  virtual bool over() const = 0;  // done or failed: nothing more is taken
  virtual int rollout_action_size() const = 0;
  // Checks a new process's status (false: refused, host told); then it is admitted.
  virtual bool admissible(const ActorReport& report) = 0;
  virtual void joined(const ActorReport& report) = 0;
  virtual void heard(const ActorReport& report) { (void)report; }
  // A process left (dead or replaced): its grant or credit goes to the others.
  virtual void departed(const StreamId& gone, const char* why) = 0;
  virtual void check_stalls(Time now) { (void)now; }
  // A chunk that passed the shared checks (sizes, epoch, sequence).
  virtual void take(const RolloutHeader& header, StepChunk chunk, Time now) = 0;
  virtual void loaded() {}
  virtual void fill_status(CoordinatorStatus& status) const { (void)status; }

  // ---- shared, under mutex_ ----
  void publish_policy(const std::vector<Grant>& grants = {});
  void admit(const ActorReport& report, Time now);
  void remove(const StreamId& gone, const char* why);
  void save_in_background(const std::string& dir);
  void record(const TrainingReport& report);
  void fail(int code, const std::string& why);
  double seconds_since_start() const;

  mutable std::mutex mutex_;
  std::unique_ptr<Trainer> trainer_;
  CoordinatorSettings settings_;
  LearnerHost& host_;
  ActorRegistry actors_;
  SequenceTracker sequences_;
  TrainingCurve curve_;
  Time training_start_, report_start_;  // the run's (or the gate's opening), the last report's
  long deaths_ = 0, stalls_ = 0;
  double checkpoint_seconds_ = 0;  // the last checkpoint's copy on the training thread
  bool failed_ = false, started_ = false;
  BackgroundWriter checkpoints_;

 private:
  bool start_gate_open();
  std::string algorithm_;
  Family family_;
  int observation_size_ = 0;
};

// The checkpoint directory a save or load service may use: `requested` ("" = checkpoint_dir)
// resolved (.., symlinks, relative parts) and under checkpoint_dir, or any with allow_any.
// "" if not allowed.
std::string allowed_checkpoint_path(const std::string& requested,
                                    const std::string& checkpoint_dir, bool allow_any);

}  // namespace sa_rl::algorithms
