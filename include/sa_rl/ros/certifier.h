#pragma once

// The certifier: for every new policy version, bounds the policy over the eps-ball around a
// sample of recent (normalized) states seen by the actors and publishes a Certificate; also
// certifies given states on request. A thin layer over sa_rl::bounds.
//
// Parameters (private, validated before any work): ~kind (kl | action | dqn, default kl),
// ~method (ibp | crown | crown-ibp, default crown-ibp), ~eps (>= 0, default 0.075),
// ~num_states (>= 1, default 256: the most recent policy observations kept).
// Subscribes: policy (sa_rl/PolicyParams), rollouts (sa_rl/Rollout).
// Publishes: certificate (sa_rl/Certificate), /diagnostics. Serves: certify (sa_rl/Certify).

#include <diagnostic_updater/diagnostic_updater.h>
#include <ros/ros.h>

#include <deque>
#include <mutex>
#include <optional>

#include "sa_rl/Certificate.h"
#include "sa_rl/Certify.h"
#include "sa_rl/PolicyParams.h"
#include "sa_rl/Rollout.h"
#include "sa_rl/bounds/bounds.h"
#include "sa_rl/ros/auth.h"
#include "sa_rl/ros/conversions.h"
#include "sa_rl/ros/rejections.h"

namespace sa_rl::ros_bridge {

// The certificate of `policy` on normalized states: per-state values (kl: the KL upper bound;
// action: the l2 bound on the action change; dqn: the worst margin, <= 0 when certified) and the
// summary (mean, median, max; for dqn, mean is the certification rate). Throws InputError when
// the kind does not fit the policy (kl without log_std, dqn with one output).
struct CertificateResult {
  std::vector<double> per_state;
  double mean = 0, median = 0, max = 0;
  // kind action: means of the l1, l2, l-inf bounds and of the output range.
  double action_l1 = 0, action_l2 = 0, action_linf = 0, action_range = 0;
};
CertificateResult certify_states(const PolicySnapshot& policy, const nn::Matrix& states,
                                 const std::string& kind, bounds::Method method, double eps,
                                 const bounds::AlphaCrownOptions& alpha = {});

class CertifierNode {
 public:
  CertifierNode(ros::NodeHandle nh, ros::NodeHandle pnh);

 private:
  void on_policy(const PolicyParams::ConstPtr& msg);
  void on_rollout(const Rollout::ConstPtr& msg);
  void take_rollout(const Rollout& msg);
  bool certify(Certify::Request& req, Certify::Response& res);
  bool answer(Certify::Request& req, Certify::Response& res);
  void publish_certificate();  // for the current policy, if there are states
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);

  ros::NodeHandle nh_, pnh_;
  GraphAuth auth_;
  std::string policy_topic_, rollouts_topic_, certify_service_;  // resolved: the tags' channels
  std::string kind_;
  bounds::Method method_ = bounds::Method::kCrownIbp;
  bounds::AlphaCrownOptions alpha_;
  double eps_ = 0.075;
  int num_states_ = 256;
  ros::Subscriber policy_sub_, rollout_sub_;
  ros::Publisher certificate_pub_;
  ros::ServiceServer service_;
  diagnostic_updater::Updater diagnostics_;
  ros::Timer diagnostics_timer_;
  std::mutex mutex_;
  std::optional<PolicySnapshot> policy_;
  std::deque<std::vector<float>> states_;
  std::optional<uint64_t> certified_version_;
  bool pending_ = false;
  RejectionCounter rejections_{"certifier"};
  long certificates_ = 0;
  double last_mean_ = 0;
};

}  // namespace sa_rl::ros_bridge
