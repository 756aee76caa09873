#pragma once

// The learner: any registered algorithm (algorithms/trainer.h) over the rollouts of any number of
// actors, hosted through the Trainer interface alone. On-policy (PPO, SA-PPO, ATLA): each
// iteration takes exactly steps_per_iteration steps of the current policy version (older
// versions and other learner epochs are rejected as stale), the trainer updates (filters, GAE,
// the update), then the node publishes the next policy version, TrainStats and a progress line,
// and checkpoints in the background.
//
// Actors come and go: the learner hears them on actor_status and grants each version's steps
// to the live ones (PolicyParams share_*). An actor silent for ~actor_timeout (not counting the
// time the learner's own update or checkpoint copy kept its heartbeats queued) is dead, and one
// that owes steps but delivers none for ~stall_timeout is stalled: its grant shrinks to what it
// delivered (those steps are kept) and the rest is granted to the others. A restarted actor
// (same id, new epoch) replaces its predecessor; a joining actor gets its share of what is
// still to come of the current version at once. Each actor process is its own stream (GAE, reward
// filter); a gap in its chunk numbers ends a trajectory with a bootstrap; duplicated or
// replayed chunks are rejected and counted. An actor reporting "failed" stops the training.
//
// Off-policy algorithms (ddpg, sa_ddpg, dqn, sa_dqn) take every chunk of any policy version into
// a replay buffer and update on uniform samples at the config's updates_per_step, enforced by
// a rate limiter: the learner hands the actors step credits (step_credits) as it updates, so an
// actor that runs ahead waits, and the learner waits for data (after warmup_steps). It
// publishes the policy (and a TrainStats report) every publish_every updates and stops after
// total_steps env steps. A dead actor's unused credit goes to the others.
//
// Parameters (private, validated before any work): ~algorithm (a registered name, checked
// against the config's regularizer; default ppo), ~env (the task; default InvertedPendulum-v2),
// ~config (the algorithm's YAML file, config/<algorithm dir>/<task>.yaml; default: the built-in
// reference settings), ~iterations (for learning-rate annealing and the ETA;
// default 100), ~seed (0), ~checkpoint_dir ("" = none), ~checkpoint_every (1: the checkpoint costs
// well under 2% of an iteration, docs/faults.md), ~resume (false), ~stall_timeout (5 s),
// ~actor_timeout (2 s), ~allow_any_checkpoint_path (false: the services write and read only under
// ~checkpoint_dir), ~steps_per_iteration (0: the config's; otherwise overrides it, so a launch file
// can hand the same number to actors), ~exit_when_done (false; true: shut the node down 2 s after
// the last iteration, which ends a launch that marks the learner required). ~total_steps
// (off-policy: env steps of the run; 0: the config's), ~training_attack (a registered attack
// name, recorded in the checkpoint), ~victim / ~victim_eps / ~victim_deterministic (train the
// adversary of a victim), ~start_after_subscribers / ~start_timeout. Subscribes: rollouts, actor_status.
// Publishes: policy (latched), train_stats, step_credits (off-policy), /diagnostics. Serves:
// save_checkpoint, load_checkpoint.

#include <diagnostic_updater/diagnostic_updater.h>
#include <ros/ros.h>

#include <chrono>
#include <condition_variable>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>

#include "sa_rl/ActorStatus.h"
#include "sa_rl/LoadCheckpoint.h"
#include "sa_rl/Rollout.h"
#include "sa_rl/SaveCheckpoint.h"
#include "sa_rl/StepCredits.h"
#include "sa_rl/TrainStats.h"
#include "sa_rl/algorithms/actor_registry.h"
#include "sa_rl/algorithms/on_policy_iteration.h"
#include "sa_rl/algorithms/rate_limiter.h"
#include "sa_rl/algorithms/trainer.h"
#include "sa_rl/common/background_writer.h"
#include "sa_rl/common/stats.h"
#include "sa_rl/ros/conversions.h"
#include "sa_rl/ros/rejections.h"

namespace sa_rl::ros_bridge {

class LearnerNode {
 public:
  LearnerNode(ros::NodeHandle nh, ros::NodeHandle pnh);
  ~LearnerNode();

 private:
  // A bad parameter or config: logged and thrown (the node's main exits with code 2).
  [[noreturn]] static void fatal(const std::string& what);
  void on_rollout(const Rollout::ConstPtr& msg);
  void take_rollout(const Rollout& msg);
  void on_status(const ActorStatus::ConstPtr& msg);
  void check_actors();
  void begin_iteration();
  // The stream delivers nothing more this version: its grant shrinks to what it delivered and
  // the rest goes to `takers`.
  void end_stream(const algorithms::StreamId& stream, const std::string& why,
                  const algorithms::LiveActors& takers);
  std::string checkpoint_path(const std::string& requested) const;  // "" if not allowed
  void run_iteration();
  void publish_policy();
  // The current state copied (on the calling thread) into a job writing it to a directory.
  using CheckpointJob = std::function<void(const std::string& dir)>;
  CheckpointJob checkpoint_job() const;
  std::string save(const std::string& dir);  // now, waiting for a background write first
  void save_in_background(const std::string& dir);
  void load(const std::string& dir);
  // The training curve so far (train_stats.csv of the checkpoints): one row per TrainStats.
  void record_train_stats(const TrainStats& stats);
  bool save_service(SaveCheckpoint::Request& req, SaveCheckpoint::Response& res);
  bool load_service(LoadCheckpoint::Request& req, LoadCheckpoint::Response& res);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);

  // ---- the off-policy family (learner_off_policy.cpp) ----
  void take_off_policy_rollout(const algorithms::StreamId& stream, algorithms::StepChunk chunk);
  void off_policy_join(const algorithms::StreamId& stream, const ActorStatus& status);
  void off_policy_loop();
  void publish_off_policy(const algorithms::OffPolicyStats& stats, double seconds, long updates);
  void publish_credits();
  void redistribute_credits();  // under mutex_

  algorithms::OffPolicyTrainer* off_ = nullptr;  // trainer_ when off-policy
  algorithms::StepCredits credits_;
  ros::Publisher credits_pub_;
  std::thread update_thread_;
  std::condition_variable data_arrived_;
  bool stop_updates_ = false, done_ = false;
  uint64_t report_steps_ = 0;  // env steps at the last report
  // Model selection (the reference's model_best): deterministic episodes every eval_every env
  // steps on a thread of their own; the best is written to <checkpoint_dir>/best.
  void start_evaluation();  // under mutex_
  std::thread eval_thread_;
  bool evaluating_ = false;
  // Episodes finished since the last report.
  double report_returns_ = 0;
  unsigned report_episodes_ = 0;

  // The algorithm: any registered trainer; on_ is it when on-policy.
  std::unique_ptr<algorithms::Trainer> trainer_;
  algorithms::OnPolicyTrainer* on_ = nullptr;
  const algorithms::TrainingProgress& progress() const { return trainer_->progress(); }
  bool finished_on_policy() const { return on_ != nullptr && on_->done(); }

  ros::NodeHandle nh_, pnh_;
  std::string env_name_, checkpoint_dir_;
  int checkpoint_every_ = 10, observation_size_ = 0, action_size_ = 0;
  ros::Subscriber rollout_sub_;
  ros::Publisher policy_pub_, stats_pub_;
  ros::ServiceServer save_srv_, load_srv_;
  diagnostic_updater::Updater diagnostics_;
  ros::Timer diagnostics_timer_;
  std::mutex mutex_;
  uint64_t learner_epoch_ = 0;
  algorithms::OnPolicyIteration iteration_steps_;
  algorithms::SequenceTracker sequences_;
  // The live actor processes (liveness, restarts, stalls); what a departure means for the steps
  // is remove_actor's: the family's grants or credits.
  algorithms::ActorRegistry actors_{2.0, 5.0};
  // A dead or replaced actor process: its stream ends (end_stream) or its credit returns.
  void remove_actor(const algorithms::StreamId& gone, const char* why);
  // A new actor process joins; a live one with its actor id is replaced (a restart).
  void admit_actor(const algorithms::StreamId& stream, int envs,
                   std::chrono::steady_clock::time_point now);
  using Clock = std::chrono::steady_clock;
  Clock::time_point iteration_start_, training_start_;
  RecentRate progress_rate_{120.0};  // env steps (off-policy) or iterations per second: the ETA
  double stall_timeout_ = 5.0, actor_timeout_ = 2.0, checkpoint_seconds_ = 0;
  // Actors are admitted only once train_stats has this many subscribers (a test or a recorder
  // that must see every iteration), within start_timeout_ of the start.
  int start_after_subscribers_ = 0;
  double start_timeout_ = 60.0;
  bool started_ = false;
  bool start_gate_open();
  algorithms::TrainingCurve curve_;  // train_stats.csv
  bool exit_when_done_ = false, allow_any_checkpoint_path_ = false, failed_ = false;
  ros::Timer exit_timer_;
  long stalls_ = 0, deaths_ = 0, regrants_this_iteration_ = 0;
  ros::Subscriber status_sub_;
  BackgroundWriter checkpoints_;  // the checkpoints' files, written off the training thread
  ros::WallTimer actors_timer_;
  RejectionCounter rejections_{"learner"};
};

}  // namespace sa_rl::ros_bridge
