#pragma once

// The evaluator: plays a frozen policy from a checkpoint through the graph (it publishes the
// policy; actors act on it, through the adversary when attacked), collects from `rollouts` the
// first ~episodes episodes in the order they started (one actor, any number of env copies; a
// lost chunk or a second actor fails the run), certifies the policy on a sample of the clean
// normalized states it saw (the certifier's `certify` service), writes summary.json atomically and,
// with ~bag, a bag of the attacked rollouts through the rosbag API; then shuts the graph down.
//
// Parameters (private, validated before any work): ~checkpoint (a directory written by the
// learner: policy.json, value.json, state.json; required), ~env (must match the checkpoint),
// ~out (directory of summary.json; required), ~episodes (>= 1, default 50), ~bag (a path, ""
// = none), ~attack, ~eps, ~seed, ~deterministic (recorded in the summary: the actors' settings),
// ~certify (true), ~certificate_eps (default: ~eps if > 0, else 0.075), ~certificate_method
// (ibp | crown | crown-ibp, default crown-ibp), ~num_states (256), ~command (recorded),
// ~state_stats ("": a YAML with state_std and optionally action_std, as state_stats writes:
// the deterministic policy's attack/certificate ball is scaled by state_std, MAD by action_std),
// ~certify_timeout (30 s: the wait for the certify service, then for its answer; past it the
// summary has certificate null and certificate_error), ~rollout_timeout (60 s without a rollout
// fails the run).
// Faults: under attack every step must have been perturbed (Rollout.perturbed); an unperturbed
// step, an actor reporting "failed" or no rollouts for ~rollout_timeout end the run with
// failure.json (the reason and the counts) instead of summary.json, and exit code 3.
// Publishes: policy (latched), /diagnostics. Subscribes: rollouts, actor_status. Calls: certify.

#include <diagnostic_updater/diagnostic_updater.h>
#include <ros/ros.h>
#include <rosbag/bag.h>

#include <chrono>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>

#include "sa_rl/ActorStatus.h"
#include "sa_rl/Certify.h"
#include "sa_rl/Rollout.h"
#include "sa_rl/common/rng.h"
#include "sa_rl/envs/start_ordered_episodes.h"
#include "sa_rl/ros/auth.h"
#include "sa_rl/ros/conversions.h"
#include "sa_rl/ros/deadline_client.h"
#include "sa_rl/ros/rejections.h"

namespace sa_rl::ros_bridge {

class EvaluatorNode {
 public:
  EvaluatorNode(ros::NodeHandle nh, ros::NodeHandle pnh);
  ~EvaluatorNode();

 private:
  void on_rollout(const Rollout::ConstPtr& msg);
  void take_rollout(const Rollout& msg);
  void on_status(const ActorStatus::ConstPtr& msg);
  void check_progress();
  void finish();
  void fail(const std::string& why);  // with mutex_ held
  nlohmann::json certify(std::string* error);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);

  ros::NodeHandle nh_, pnh_;
  GraphAuth auth_;
  std::string rollouts_topic_, status_topic_, certify_service_;  // resolved: the tags' channels
  std::string checkpoint_, env_name_, out_, bag_path_, attack_, certificate_method_, command_,
      state_stats_;
  int episodes_wanted_ = 50, num_states_ = 256, seed_ = 0;
  double eps_ = 0, certificate_eps_ = 0.075, certify_timeout_ = 30, rollout_timeout_ = 60;
  bool deterministic_ = true, certify_ = true, done_ = false;
  PolicySnapshot policy_;
  ros::Publisher policy_pub_;
  ros::Subscriber rollout_sub_;
  std::unique_ptr<DeadlineClient<Certify>> certify_client_;
  ros::Subscriber status_sub_;
  ros::WallTimer progress_timer_;
  std::chrono::steady_clock::time_point last_rollout_;
  long perturbed_steps_ = 0, unperturbed_steps_ = 0;
  diagnostic_updater::Updater diagnostics_;
  ros::Timer diagnostics_timer_;
  std::mutex mutex_;
  std::optional<rosbag::Bag> bag_;
  std::optional<envs::StartOrderedEpisodes> order_;
  uint32_t stream_actor_ = 0;
  uint64_t stream_epoch_ = 0, next_sequence_ = 0;
  int order_copies_ = 0;
  std::vector<double> returns_;
  std::vector<uint32_t> lengths_;
  long env_steps_ = 0, rollouts_ = 0;
  double max_perturbation_ = 0, sum_perturbation_ = 0;
  std::vector<std::vector<float>> sample_;  // reservoir of clean normalized states
  long seen_states_ = 0;
  Rng rng_{0};
  std::chrono::steady_clock::time_point start_;
  RejectionCounter rejections_{"evaluator"};
};

}  // namespace sa_rl::ros_bridge
