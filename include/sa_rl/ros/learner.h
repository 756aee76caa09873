#pragma once

// The learner node: any registered algorithm (algorithms/trainer.h) trained on the rollouts of
// any number of actors. The work is the core's LearnerCoordinator
// (algorithms/learner_coordinator.h: grants or step credits, liveness, updates, checkpoints);
// this node reads its parameters, translates messages to coordinator calls and its answers to
// messages, and serves the checkpoint services and /diagnostics.
//
// Parameters (private, validated before any work): ~algorithm (a registered name; default ppo),
// ~env (the task; default InvertedPendulum-v2), ~config (the algorithm's YAML file,
// config/<algorithm dir>/<task>.yaml; default: the built-in reference settings), ~iterations
// (on-policy: the run's iterations, for learning-rate annealing and the ETA; default 100), ~seed
// (0), ~checkpoint_dir ("" = none), ~checkpoint_every (1: the checkpoint costs well under 2% of
// an iteration, docs/faults.md), ~resume (false), ~stall_timeout (5 s), ~actor_timeout (2 s),
// ~allow_any_checkpoint_path (false: the services write and read only under ~checkpoint_dir),
// ~steps_per_iteration (0: the config's; otherwise overrides it, so a launch file can hand the
// same number to actors), ~total_steps (off-policy: env steps of the run; 0: the config's),
// ~exit_when_done (false; true: shut the node down 2 s after the run completes, which ends a
// launch that marks the learner required), ~training_attack / ~training_attack_eps /
// ~training_attack_ratio (the actors' attack during training, recorded in the checkpoint),
// ~victim / ~victim_eps / ~victim_deterministic / ~victim_kind (train the adversary of a victim:
// sa_rl or paad), ~start_after_subscribers / ~start_timeout (admit actors only once train_stats
// has that many subscribers). Subscribes: rollouts, actor_status. Publishes: policy (latched),
// train_stats, step_credits (off-policy), /diagnostics. Serves: save_checkpoint, load_checkpoint.
// Every message and call is signed and checked (ros/auth.h: ~auth, ~auth_key_file); an
// unauthenticated call is answered ok = false and does nothing.

#include <diagnostic_updater/diagnostic_updater.h>
#include <ros/ros.h>

#include <memory>
#include <mutex>
#include <string>

#include "sa_rl/ActorStatus.h"
#include "sa_rl/LoadCheckpoint.h"
#include "sa_rl/Rollout.h"
#include "sa_rl/SaveCheckpoint.h"
#include "sa_rl/algorithms/learner_coordinator.h"
#include "sa_rl/ros/auth.h"
#include "sa_rl/ros/rejections.h"

namespace sa_rl::ros_bridge {

class LearnerNode : public algorithms::LearnerHost {
 public:
  LearnerNode(ros::NodeHandle nh, ros::NodeHandle pnh);
  ~LearnerNode() override;

  // algorithms::LearnerHost: the coordinator's answers as messages.
  void publish_policy(const algorithms::PolicySnapshot& policy, uint64_t learner_epoch,
                      const std::vector<algorithms::Grant>& grants) override;
  void publish_credits(
      uint64_t learner_epoch,
      const std::vector<std::pair<algorithms::StreamId, int64_t>>& credits) override;
  void publish_report(const algorithms::TrainingReport& report) override;
  void reject(const std::string& kind, const std::string& why) override;
  void finished() override;
  void failed(int code, const std::string& why) override;

 private:
  // A bad parameter or config: logged and thrown (the node's main exits with code 2).
  [[noreturn]] static void fatal(const std::string& what);
  void on_rollout(const Rollout::ConstPtr& msg);
  void on_status(const ActorStatus::ConstPtr& msg);
  bool save_service(SaveCheckpoint::Request& req, SaveCheckpoint::Response& res);
  bool load_service(LoadCheckpoint::Request& req, LoadCheckpoint::Response& res);
  // The services' work, once their requests are authenticated (GraphAuth::serve).
  void save(const SaveCheckpoint::Request& req, SaveCheckpoint::Response& res);
  void load(const LoadCheckpoint::Request& req, LoadCheckpoint::Response& res);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);

  ros::NodeHandle nh_, pnh_;
  GraphAuth auth_;
  // Resolved names: the channels tags are made and checked for.
  std::string rollouts_topic_, status_topic_, save_service_name_, load_service_name_;
  bool exit_when_done_ = false, allow_any_checkpoint_path_ = false;
  ros::Publisher policy_pub_, stats_pub_, credits_pub_;
  ros::Subscriber rollout_sub_, status_sub_;
  ros::ServiceServer save_srv_, load_srv_;
  diagnostic_updater::Updater diagnostics_;
  ros::Timer diagnostics_timer_, exit_timer_;
  ros::WallTimer actors_timer_;
  RejectionCounter rejections_{"learner"};
  // Rollout ingest, for /diagnostics and the capacity benchmark (scripts/bench_capacity.py):
  // cumulative, so that a reader takes the rates over its own window.
  struct Ingest {
    std::mutex mutex;
    uint64_t chunks = 0, steps = 0;
    double handler_seconds = 0;  // wall time in on_rollout: conversion, checks, the coordinator
    double latency_seconds = 0;  // sum over chunks of receipt - the actor's header stamp
    double latency_max_seconds = 0;  // since the last diagnostics report
  } ingest_;
  std::unique_ptr<algorithms::LearnerCoordinator> coordinator_;  // last: stopped first
};

}  // namespace sa_rl::ros_bridge
