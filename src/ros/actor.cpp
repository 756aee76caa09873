#include "sa_rl/ros/actor.h"

#include <boost/make_shared.hpp>

#include "sa_rl/EpisodeStats.h"
#include "sa_rl/Perturb.h"
#include "sa_rl/Rollout.h"
#include "sa_rl/common/error.h"

namespace sa_rl::ros_bridge {

ActorNode::ActorNode(ros::NodeHandle nh, ros::NodeHandle pnh)
    : nh_(nh), pnh_(pnh), diagnostics_(nh, pnh) {
  route_core_log_to_rosconsole();
  pnh_.param<std::string>("env", env_name_, "InvertedPendulum-v2");
  pnh_.param("envs", envs_, 4);
  pnh_.param("threads", threads_, 1);
  pnh_.param("seed", seed_, 0);
  pnh_.param("actor_id", actor_id_, 0);
  pnh_.param("steps_per_version", steps_per_version_, 2048);
  pnh_.param("chunk_steps", chunk_steps_, 64);
  pnh_.param<std::string>("mode", mode_, "on_policy");
  pnh_.param<std::string>("attack", attack_, "none");
  pnh_.param("eps", eps_, 0.0);
  pnh_.param<std::string>("learner", learner_name_, "learner");
  pnh_.param("deterministic", deterministic_, false);
  pnh_.param("update_filter", update_filter_, true);
  learner_name_ = ros::names::resolve(nh_.getNamespace(), learner_name_);
  auto fatal = [](const std::string& what) {
    ROS_FATAL("actor: %s", what.c_str());
    throw InputError(what);
  };
  if (envs_ < 1) fatal("~envs: expected an integer >= 1");
  if (threads_ < 1) fatal("~threads: expected an integer >= 1");
  if (seed_ < 0 || actor_id_ < 0) fatal("~seed and ~actor_id: expected integers >= 0");
  if (chunk_steps_ < 1) fatal("~chunk_steps: expected an integer >= 1");
  if (steps_per_version_ < envs_ || steps_per_version_ % envs_ != 0) {
    fatal("~steps_per_version: expected a positive multiple of ~envs (" + std::to_string(envs_) +
          ")");
  }
  if (mode_ != "on_policy" && mode_ != "streaming")
    fatal("~mode: expected on_policy or streaming, got '" + mode_ + "'");
  if (!(eps_ >= 0)) fatal("~eps: expected a number >= 0");
  try {
    env_ =
        std::make_unique<envs::VectorEnv>(env_name_, envs_, static_cast<uint64_t>(seed_), threads_);
  } catch (const InputError& e) {
    fatal(std::string("~env: ") + e.what());
  }
  ROS_INFO(
      "actor %d: ~env = %s, ~envs = %d, ~steps_per_version = %d, ~chunk_steps = %d, ~mode = %s, "
      "~attack = %s, "
      "~eps = %g, ~seed = %d, ~deterministic = %s, ~update_filter = %s",
      actor_id_, env_name_.c_str(), envs_, steps_per_version_, chunk_steps_, mode_.c_str(),
      attack_.c_str(), eps_, seed_, deterministic_ ? "true" : "false",
      update_filter_ ? "true" : "false");
  filter_ = nn::ObservationFilter(env_->observation_size(), 10.0);
  filter_.set_frozen(!update_filter_);
  collector_ = std::make_unique<algorithms::RolloutCollector>(*env_, filter_, 10.0);
  collector_->set_deterministic(deterministic_);
  // Messages published before a subscriber is connected are lost, and an on-policy iteration
  // would then never complete: note who is connected and publish only once the learner is.
  ros::AdvertiseOptions options = ros::AdvertiseOptions::create<Rollout>(
      "rollouts", 100,
      [this](const ros::SingleSubscriberPublisher& p) {
        on_subscriber(p.getSubscriberName(), true);
      },
      [this](const ros::SingleSubscriberPublisher& p) {
        on_subscriber(p.getSubscriberName(), false);
      },
      ros::VoidConstPtr(), nullptr);
  rollout_pub_ = nh_.advertise(options);
  episode_pub_ = nh_.advertise<EpisodeStats>("episodes", 100);
  policy_sub_ = nh_.subscribe("policy", 1, &ActorNode::on_policy, this);
  diagnostics_.setHardwareID("sa_rl");
  diagnostics_.add("actor " + std::to_string(actor_id_), this, &ActorNode::diagnose);
  diagnostics_timer_ = nh_.createTimer(ros::Duration(1.0),
                                       [this](const ros::TimerEvent&) { diagnostics_.update(); });
  worker_ = std::thread([this] { run(); });
}

ActorNode::~ActorNode() {
  stop_ = true;
  policy_changed_.notify_all();
  if (worker_.joinable()) worker_.join();
}

void ActorNode::on_subscriber(const std::string& name, bool connected) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (name == learner_name_) learner_connected_ = connected;
  }
  policy_changed_.notify_all();
}

void ActorNode::on_policy(const PolicyParams::ConstPtr& msg) {
  try {
    PolicySnapshot s = snapshot_from_msg(*msg);
    if (s.policy.network.input_size() != env_->observation_size() ||
        s.policy.network.output_size() != env_->action_size() ||
        static_cast<int>(s.policy.log_std.size()) != env_->action_size() || !s.value) {
      throw InputError("a Gaussian policy and a value network for " + env_name_ + " (" +
                       std::to_string(env_->observation_size()) + " observations, " +
                       std::to_string(env_->action_size()) + " actions) were expected");
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      latest_ = std::move(s);
    }
    policy_changed_.notify_all();
  } catch (const InputError& e) {
    rejections_.reject("policy", e.what());
  }
}

nn::Matrix ActorNode::perturb(const nn::Matrix& observations) {
  Perturb srv;
  srv.request.policy_version = acting_version_;
  srv.request.attack = attack_;
  srv.request.eps = eps_;
  srv.request.batch = static_cast<uint32_t>(observations.rows());
  srv.request.observation_size = static_cast<uint32_t>(observations.cols());
  srv.request.observations.assign(observations.data(), observations.data() + observations.size());
  const auto start = std::chrono::steady_clock::now();
  const bool called = perturb_client_.call(srv);
  perturb_nanoseconds_ +=
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - start)
          .count();
  ++perturb_calls_;
  if (!called || !srv.response.ok ||
      srv.response.observations.size() != srv.request.observations.size()) {
    ++perturb_failures_;
    rejections_.reject("perturb",
                       srv.response.error.empty() ? "the perturb call failed" : srv.response.error);
    return observations;  // act on the clean observation rather than stall
  }
  return Eigen::Map<const nn::Matrix>(srv.response.observations.data(), observations.rows(),
                                      observations.cols());
}

void ActorNode::run() {
  if (attack_ != "none") {
    ROS_INFO("actor %d: waiting for the perturb service", actor_id_);
    while (!stop_ && ros::ok() && !ros::service::waitForService("perturb", ros::Duration(1.0))) {
    }
    perturb_client_ = nh_.serviceClient<Perturb>("perturb", true);
  }
  ROS_INFO("actor %d: waiting for a policy on %s and for %s to subscribe to %s", actor_id_,
           policy_sub_.getTopic().c_str(), learner_name_.c_str(), rollout_pub_.getTopic().c_str());
  std::optional<uint64_t> done_version;
  Rng rng(static_cast<uint64_t>(seed_) * 7919 + static_cast<uint64_t>(actor_id_));
  const algorithms::Perturbation hook = [this](const nn::Matrix& obs) { return perturb(obs); };
  while (!stop_ && ros::ok()) {
    PolicySnapshot policy;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      // Chunks published before the learner's subscription is connected are lost.
      auto ready = [&] {
        return learner_connected_ && latest_ &&
               (mode_ == "streaming" || !done_version || latest_->version > *done_version);
      };
      policy_changed_.wait_for(lock, std::chrono::milliseconds(200),
                               [&] { return stop_ || ready(); });
      if (stop_ || !ready()) continue;
      policy = *latest_;
    }
    acting_version_ = policy.version;
    // The policy's filter is the learner's: start from it, keep updating it while acting.
    if (policy.policy.observation_filter && policy.policy.observation_filter->stats().count() > 0) {
      filter_.stats().restore(policy.policy.observation_filter->stats().count(),
                              policy.policy.observation_filter->stats().mean(),
                              policy.policy.observation_filter->stats().m2());
      collector_->renormalize();
    }
    const algorithms::GaussianPolicy gaussian{policy.policy.network, policy.policy.log_std};
    int left = steps_per_version_ / envs_;
    while (left > 0 && !stop_ && ros::ok()) {
      const int n = std::min(left, chunk_steps_);
      const algorithms::StepChunk chunk = collector_->collect_steps(
          gaussian, *policy.value, n, rng, attack_ != "none" ? &hook : nullptr);
      // Published as a shared pointer: subscribers in the same process get it without a copy.
      const Rollout::Ptr out = boost::make_shared<Rollout>(
          to_msg(chunk, static_cast<uint32_t>(actor_id_), policy.version));
      Rollout& msg = *out;
      msg.header.stamp = ros::Time::now();
      rollout_pub_.publish(out);
      if (!chunk.finished.empty()) {
        EpisodeStats e;
        e.header.stamp = msg.header.stamp;
        e.actor_id = static_cast<uint32_t>(actor_id_);
        e.policy_version = policy.version;
        e.returns.assign(msg.episode_returns.begin(), msg.episode_returns.end());
        e.lengths = msg.episode_lengths;
        episode_pub_.publish(e);
        episodes_ += static_cast<long>(chunk.finished.size());
      }
      steps_ += static_cast<long>(n) * envs_;
      ++chunks_;
      left -= n;
      if (mode_ == "streaming") {
        std::lock_guard<std::mutex> lock(mutex_);
        if (latest_ && latest_->version != policy.version) break;  // act with the newer policy
      }
    }
    done_version = policy.version;
  }
}

void ActorNode::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status) {
  rejections_.report(status, "some messages were rejected or perturb calls failed");
  status.add("env_steps", steps_.load());
  status.add("chunks", chunks_.load());
  status.add("episodes", episodes_.load());
  status.add("policy_version", acting_version_.load());
  status.add("perturb_failures", perturb_failures_.load());
  status.add("perturb_calls", perturb_calls_.load());
  // Mean round trip of a perturb call (one batch of envs observations), since the start.
  status.add("perturb_round_trip_us",
             perturb_calls_ > 0 ? 1e-3 * static_cast<double>(perturb_nanoseconds_.load()) /
                                      static_cast<double>(perturb_calls_.load())
                                : 0.0);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    status.add("learner_connected", learner_connected_ ? "yes" : "no");
  }
}

}  // namespace sa_rl::ros_bridge
