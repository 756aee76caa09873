#pragma once

// The learner: PPO over the rollouts of any number of actors. Each iteration takes exactly
// steps_per_iteration steps of the current policy version (older versions are rejected as
// stale), updates the observation filter from the raw observations, runs the PPO update, then
// publishes the next policy version, TrainStats and a progress line, and checkpoints.
//
// Parameters (private, validated before any work): ~env (the task, for the shapes; default
// InvertedPendulum-v2), ~config (a PPO YAML file; default: the built-in reference settings),
// ~iterations (for learning-rate annealing and the ETA; default 100), ~seed (0),
// ~checkpoint_dir ("" = none), ~checkpoint_every (10), ~resume (false), ~stall_timeout (5 s: an
// iteration that received some steps but no rollout for this long is abandoned and the policy
// re-issued as the next version, so a lost chunk cannot stall training), ~steps_per_iteration
// (0: the config's; otherwise overrides it, so a launch file can hand the same number to actors),
// ~exit_when_done (false; true: shut the node down 2 s after the last iteration, which ends a
// launch that marks the learner required).
// Subscribes: rollouts. Publishes: policy (latched), train_stats, /diagnostics.
// Serves: save_checkpoint, load_checkpoint.

#include <diagnostic_updater/diagnostic_updater.h>
#include <ros/ros.h>

#include <chrono>
#include <map>
#include <mutex>

#include "sa_rl/LoadCheckpoint.h"
#include "sa_rl/Rollout.h"
#include "sa_rl/SaveCheckpoint.h"
#include "sa_rl/algorithms/ppo.h"
#include "sa_rl/ros/conversions.h"
#include "sa_rl/ros/rejections.h"

namespace sa_rl::ros_bridge {

class LearnerNode {
 public:
  LearnerNode(ros::NodeHandle nh, ros::NodeHandle pnh);

 private:
  void on_rollout(const Rollout::ConstPtr& msg);
  void run_iteration();
  void publish_policy();
  PolicySnapshot snapshot() const;
  std::string algorithm_name() const;        // ppo, sa_ppo_sgld, sa_ppo_convex
  std::string save(const std::string& dir);  // returns the directory written
  void load(const std::string& dir);
  bool save_service(SaveCheckpoint::Request& req, SaveCheckpoint::Response& res);
  bool load_service(LoadCheckpoint::Request& req, LoadCheckpoint::Response& res);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);
  void check_stall();

  ros::NodeHandle nh_, pnh_;
  std::string env_name_, checkpoint_dir_;
  int iterations_ = 100, checkpoint_every_ = 10, observation_size_ = 0, action_size_ = 0;
  algorithms::PpoConfig config_;
  std::unique_ptr<algorithms::PpoLearner> learner_;
  nn::ObservationFilter filter_;
  algorithms::RewardScaler reward_scaler_;
  ros::Subscriber rollout_sub_;
  ros::Publisher policy_pub_, stats_pub_;
  ros::ServiceServer save_srv_, load_srv_;
  diagnostic_updater::Updater diagnostics_;
  ros::Timer diagnostics_timer_;
  std::mutex mutex_;
  uint64_t version_ = 0, iteration_ = 0, env_steps_ = 0;
  std::map<uint32_t, std::vector<algorithms::StepChunk>> buffer_;  // per actor, in arrival order
  long buffered_steps_ = 0;
  std::chrono::steady_clock::time_point iteration_start_, training_start_, last_rollout_,
      last_publish_;
  double stall_timeout_ = 5.0;
  bool exit_when_done_ = false;
  ros::Timer exit_timer_;
  long stalls_ = 0;
  ros::Timer stall_timer_;
  RejectionCounter rejections_{"learner"};
};

}  // namespace sa_rl::ros_bridge
