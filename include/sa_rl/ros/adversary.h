#pragma once

// The adversary: the `perturb` service. It applies a named attack to a batch of normalized
// observations, enforces ||s' - s||_inf <= eps (projecting and counting any excess), tracks the
// policies from `policy`, and reports on /diagnostics. A thin layer over sa_rl::attacks.
// The victim is the policy the request names (learner_epoch, policy_version: the one its actor
// acts with), kept among the last few received; one on its way is waited for up to
// ~policy_wait, else the newest is attacked and counted (victim_version_mismatches). Until the
// first policy arrives every attack but none is refused (the ball's per-dimension scale and
// clip come from the policy); actors retry refused calls.
//
// Parameters (private, validated before any work): ~seed (int, 0): the attacks' random stream;
// ~attack_steps (10), ~attack_step_size (0: eps / steps), ~sgld_beta (1e-5): the gradient
// attacks' search (attacks/ball_search.h); ~rs_mad_alpha (0.9); ~rs_critic ("": a Robust Sarsa
// critic network file written by rs_train, needed by the rs and rs_mad attacks);
// ~adversary_policy ("": the learned adversary's network file, from the normalized state to one
// value per dimension, needed by the optimal attack); ~policy_wait (0.5 s, >= 0): how long an
// answer waits for the version it names.
// Subscribes: policy (sa_rl/PolicyParams, latched; on a thread of its own, so that it arrives
// while an answer waits for it). Serves: perturb (sa_rl/Perturb), also to
// actors in the same process directly (ros/local_service.h).

#include <diagnostic_updater/diagnostic_updater.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>

#include <atomic>
#include <mutex>
#include <optional>

#include "sa_rl/Perturb.h"
#include "sa_rl/PolicyParams.h"
#include "sa_rl/attacks/attack.h"
#include "sa_rl/common/rng.h"
#include "sa_rl/ros/auth.h"
#include "sa_rl/ros/conversions.h"
#include "sa_rl/ros/local_service.h"
#include "sa_rl/ros/policy_history.h"
#include "sa_rl/ros/rejections.h"

namespace sa_rl::ros_bridge {

class AdversaryNode {
 public:
  AdversaryNode(ros::NodeHandle nh, ros::NodeHandle pnh);

 private:
  bool perturb(Perturb::Request& req, Perturb::Response& res);
  bool answer(Perturb::Request& req, Perturb::Response& res);
  void on_policy(const PolicyParams::ConstPtr& msg);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);

  ros::NodeHandle nh_, pnh_;
  GraphAuth auth_;
  std::string policy_topic_, perturb_service_;  // resolved: the channels of their tags
  ros::ServiceServer service_;
  diagnostic_updater::Updater diagnostics_;
  ros::Timer diagnostics_timer_;
  Rng rng_;  // from ~seed; each call draws from its own split (actor_id, call)
  PolicyHistory policies_;
  std::mutex attack_mutex_;  // one attack at a time (direct callers come on their own threads)
  double policy_wait_ = 0.5;
  attacks::AttackOptions options_;
  std::optional<nn::Network> rs_critic_;
  std::optional<nn::NetworkFile> adversary_policy_;  // the learned adversary (attack optimal)
  std::optional<nn::NetworkFile> director_policy_;   // PA-AD's director (attack paad)
  RejectionCounter rejections_{"adversary"};
  std::atomic<long> requests_{0}, perturbed_rows_{0}, out_of_budget_{0},
      victim_version_mismatches_{0}, older_victims_{0};
  // Time inside the perturb handler (the request's check, the answer, its signing) and inside
  // the answer alone, summed over calls: what the handler adds beyond the attack, on
  // /diagnostics (docs/known_problems.md: the signed round trip's extra microseconds).
  std::atomic<long> handled_calls_{0}, handler_ns_{0}, answer_ns_{0};
  // The policy subscription's own queue and thread: stopped first, before what it fills.
  ros::CallbackQueue policy_queue_;
  ros::Subscriber policy_sub_;
  std::unique_ptr<ros::AsyncSpinner> policy_spinner_;
  // Last: withdrawn (waiting for direct calls under way) before the state its handler reads.
  std::unique_ptr<LocalService<Perturb>> local_service_;
};

}  // namespace sa_rl::ros_bridge
