#pragma once

// The actor: owns a vectorized env, acts with the latest policy from `policy`, optionally asks
// the adversary (`perturb`) for the observations the policy sees, and publishes its experience
// in Rollout chunks. On-policy mode collects, per policy version, exactly the steps the learner
// granted this actor process in PolicyParams (share_*), and otherwise waits; streaming mode
// keeps acting with the latest policy, ~steps_per_version steps between looks at a new one.
// Each process draws an epoch at start and numbers its chunks, so the learner never splices a
// restarted actor's steps onto its predecessor's. It announces itself on `actor_status` (2 Hz).
// Under attack, a step is published only if the adversary answered for it: a failed, late or
// refused perturb call is retried with a fresh client, at least ~perturb_retries times and for
// ~service_timeout s after the first failure (a respawned adversary refuses until it has the
// policy); after that the actor reports "failed" on actor_status and ends its process (code 3).
//
// Parameters (private, validated before any work): ~env (a registered task, default
// InvertedPendulum-v2), ~envs (copies, default 4), ~threads (1), ~seed (0), ~actor_id (0),
// ~steps_per_version (2048), ~chunk_steps (steps per copy per Rollout, 64), ~mode (on_policy |
// streaming | off_policy), ~attack (none), ~eps (0), ~learner (the learner's node name, "learner":
// the actor publishes only once that node is connected to `rollouts`, so no chunk is lost at start;
// when the learner is a nodelet in the actor's manager, its subscription has the manager's name),
// ~deterministic (false: sample actions; true: act with the mean, for evaluation),
// ~update_filter (true: keep updating the policy's observation filter while acting, as in
// training; false: use it frozen, for evaluation), ~perturb_timeout (2 s), ~perturb_retries (3),
// ~service_timeout (30 s: the wait for the perturb service at start, and how long a failing
// adversary is retried), ~local_perturb (true: an adversary in the same process, a nodelet in the
// actor's manager, is called directly instead of over loopback TCP; ros/local_service.h).
// Subscribes: policy, step_credits (off_policy). Publishes: rollouts (sa_rl/Rollout), episodes
// (sa_rl/EpisodeStats), actor_status (sa_rl/ActorStatus), /diagnostics. Calls: perturb (when
// ~attack is not none). Every message and call is signed and checked (ros/auth.h: ~auth,
// ~auth_key_file).

#include <diagnostic_updater/diagnostic_updater.h>
#include <ros/ros.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <map>
#include <memory>
#include <thread>

#include "sa_rl/ActorStatus.h"
#include "sa_rl/Perturb.h"
#include "sa_rl/PolicyParams.h"
#include "sa_rl/StepCredits.h"
#include "sa_rl/algorithms/collectors.h"
#include "sa_rl/algorithms/off_policy.h"
#include "sa_rl/algorithms/ppo.h"
#include "sa_rl/envs/vector_env.h"
#include "sa_rl/ros/auth.h"
#include "sa_rl/ros/conversions.h"
#include "sa_rl/ros/deadline_client.h"
#include "sa_rl/ros/process.h"
#include "sa_rl/ros/rejections.h"

namespace sa_rl::ros_bridge {

class ActorNode {
 public:
  ActorNode(ros::NodeHandle nh, ros::NodeHandle pnh);
  ~ActorNode();

 private:
  void on_policy(const PolicyParams::ConstPtr& msg);
  void on_credits(const StepCredits::ConstPtr& msg);
  void act_deterministic(const PolicySnapshot& policy, Rng& rng,
                         const algorithms::Perturbation* hook);
  void on_subscriber(const std::string& name, bool connected);
  void run();
  void act();
  nn::Matrix perturb(const nn::Matrix& observations);
  void publish_chunk(const algorithms::StepChunk& chunk, const PolicySnapshot& policy);
  void publish_status();
  // ATLA's adversary iterations: the task's adversary MDP over the agent of `policy` (made at the
  // first one; later ones hand it the newer agent, its episodes going on).
  void prepare_atla_adversary(const PolicySnapshot& policy);
  void fail(const std::string& why);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& status);

  ros::NodeHandle nh_, pnh_;
  GraphAuth auth_;
  std::string policy_topic_, credits_topic_;  // resolved: the channels their tags are checked for
  std::string env_name_, mode_, attack_, learner_name_;
  bool learner_connected_ = false, deterministic_ = false, update_filter_ = true,
       record_simulator_states_ = false, local_perturb_ = true;
  std::string perturb_service_;  // resolved, the key of a same-process adversary's offer
  int envs_ = 4, threads_ = 1, seed_ = 0, actor_id_ = 0, steps_per_version_ = 2048,
      chunk_steps_ = 64;
  double eps_ = 0, attack_ratio_ = 1.0, perturb_timeout_ = 2.0, service_timeout_ = 30.0;
  int perturb_retries_ = 3;
  uint64_t epoch_ = 0;
  std::atomic<uint64_t> sequence_{0};
  uint64_t calls_made_ = 0;  // perturb calls (not retries), numbering their requests
  std::unique_ptr<envs::VectorEnv> env_;
  nn::ObservationFilter filter_;
  std::unique_ptr<algorithms::RolloutCollector> collector_;
  std::unique_ptr<algorithms::DeterministicCollector> deterministic_collector_;
  bool trains_adversary_of_victim_ = false;  // ~victim set
  // ATLA (policies with an atla_role): the adversary's env copies, filter and collector, the
  // agent version its MDP holds, and the stream of the adversary's draws in agent iterations.
  std::unique_ptr<envs::VectorEnv> atla_env_;
  nn::ObservationFilter atla_filter_;
  std::unique_ptr<algorithms::RolloutCollector> atla_collector_;
  std::optional<std::pair<uint64_t, uint64_t>> atla_victim_;  // (learner epoch, version)
  Rng atla_rng_{0};
  ros::Subscriber credits_sub_;
  std::optional<std::pair<uint64_t, long>> credit_;  // off-policy: (learner epoch, allowed steps)
  ros::Subscriber policy_sub_;
  ros::Publisher rollout_pub_, episode_pub_, status_pub_;
  std::unique_ptr<DeadlineClient<Perturb>> perturb_client_;
  ros::WallTimer status_timer_;
  diagnostic_updater::Updater diagnostics_;
  ros::Timer diagnostics_timer_;
  std::mutex mutex_;
  std::condition_variable policy_changed_;
  std::optional<PolicySnapshot> latest_;
  uint64_t latest_learner_epoch_ = 0;
  std::map<uint32_t, long> latest_grants_;  // this process's grants in the latest policy: id, steps
  std::string state_ = "waiting", error_;
  RejectionCounter rejections_{"actor"};
  std::atomic<long> steps_{0}, chunks_{0}, episodes_{0}, perturb_failures_{0}, perturb_calls_{0},
      perturb_nanoseconds_{0}, perturb_retries_done_{0}, perturb_local_calls_{0},
      perturb_service_nanoseconds_{0}, perturb_service_calls_{0};  // inside roscpp's call (TCP)
  std::atomic<uint64_t> acting_version_{0}, acting_learner_epoch_{0};
  // The acting policy is recurrent: perturb requests carry its LSTM states (worker thread only).
  bool acting_recurrent_ = false;
  std::atomic<bool> stop_{false};
  std::thread worker_;
};

}  // namespace sa_rl::ros_bridge
