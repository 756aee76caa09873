#include "sa_rl/ros/evaluator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "sa_rl/Certify.h"
#include "sa_rl/PolicyParams.h"
#include "sa_rl/algorithms/checkpoint.h"
#include "sa_rl/bounds/bounds.h"
#include "sa_rl/common/atomic_file.h"
#include "sa_rl/common/error.h"
#include "sa_rl/common/stats.h"
#include "sa_rl/envs/env.h"

namespace sa_rl::ros_bridge {

namespace {

// JSON has no NaN: absent values are null.
nlohmann::json number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

}  // namespace

EvaluatorNode::EvaluatorNode(ros::NodeHandle nh, ros::NodeHandle pnh)
    : nh_(nh), pnh_(pnh), diagnostics_(nh, pnh) {
  route_core_log_to_rosconsole();
  pnh_.param<std::string>("checkpoint", checkpoint_, "");
  pnh_.param<std::string>("env", env_name_, "");
  pnh_.param<std::string>("out", out_, "");
  pnh_.param("episodes", episodes_wanted_, 50);
  pnh_.param<std::string>("bag", bag_path_, "");
  pnh_.param<std::string>("attack", attack_, "none");
  pnh_.param("eps", eps_, 0.0);
  pnh_.param("seed", seed_, 0);
  pnh_.param("deterministic", deterministic_, true);
  pnh_.param("certify", certify_, true);
  pnh_.param("certificate_eps", certificate_eps_, -1.0);
  pnh_.param<std::string>("certificate_method", certificate_method_, "crown-ibp");
  pnh_.param("num_states", num_states_, 256);
  pnh_.param<std::string>("command", command_, "");
  auto fatal = [](const std::string& what) {
    ROS_FATAL("evaluator: %s", what.c_str());
    throw InputError(what);
  };
  if (checkpoint_.empty()) fatal("~checkpoint: required (a directory written by the learner)");
  if (out_.empty()) fatal("~out: required (the directory of summary.json)");
  if (episodes_wanted_ < 1) fatal("~episodes: expected an integer >= 1");
  if (num_states_ < 1) fatal("~num_states: expected an integer >= 1");
  if (seed_ < 0) fatal("~seed: expected an integer >= 0");
  if (!(eps_ >= 0) || !std::isfinite(eps_)) fatal("~eps: expected a finite number >= 0");
  if (certificate_eps_ < 0) certificate_eps_ = eps_ > 0 ? eps_ : 0.075;
  try {
    bounds::method_from_string(certificate_method_);
  } catch (const InputError& e) {
    fatal(std::string("~certificate_method: ") + e.what());
  }
  std::string checkpoint_env;
  try {
    algorithms::Checkpoint c = algorithms::read_checkpoint(checkpoint_);
    policy_ = std::move(c.policy);
    checkpoint_env = c.env;
  } catch (const InputError& e) {
    fatal(std::string("~checkpoint: ") + e.what());
  }
  if (env_name_.empty()) env_name_ = checkpoint_env;
  if (!checkpoint_env.empty() && checkpoint_env != env_name_) {
    fatal("~env: " + env_name_ + ", but the checkpoint is of " + checkpoint_env);
  }
  try {
    const auto env = envs::make_env(env_name_);
    if (env->observation_size() != policy_.policy.network.input_size() ||
        env->action_size() != policy_.policy.network.output_size()) {
      fatal("~checkpoint: its policy does not fit " + env_name_ + "'s observations and actions");
    }
  } catch (const InputError& e) {
    fatal(std::string("~env: ") + e.what());
  }
  if (!policy_.policy.observation_filter)
    fatal("~checkpoint: policy.json has no observation filter");
  std::error_code ec;
  std::filesystem::create_directories(out_, ec);
  if (ec) fatal("~out: cannot create " + out_ + ": " + ec.message());
  if (!bag_path_.empty()) {
    const std::filesystem::path parent = std::filesystem::path(bag_path_).parent_path();
    if (!parent.empty()) std::filesystem::create_directories(parent, ec);
    if (ec) fatal("~bag: cannot create " + parent.string() + ": " + ec.message());
    bag_.emplace();
    try {
      bag_->open(bag_path_ + ".active", rosbag::bagmode::Write);
    } catch (const rosbag::BagException& e) {
      fatal(std::string("~bag: ") + e.what());
    }
  }
  rng_ = Rng(static_cast<uint64_t>(seed_) * 31 + 17);
  ROS_INFO(
      "evaluator: ~checkpoint = %s (policy version %lu), ~env = %s, ~episodes = %d, ~attack = %s, "
      "~eps = %g, ~seed = %d, ~bag = '%s', ~out = %s, certificate %s at eps %g",
      checkpoint_.c_str(), static_cast<unsigned long>(policy_.version), env_name_.c_str(),
      episodes_wanted_, attack_.c_str(), eps_, seed_, bag_path_.c_str(), out_.c_str(),
      certify_ ? certificate_method_.c_str() : "off", certificate_eps_);
  policy_pub_ = nh_.advertise<PolicyParams>("policy", 1, true);
  PolicyParams policy_msg = to_msg(policy_);
  policy_msg.header.stamp = ros::Time::now();
  policy_pub_.publish(policy_msg);
  if (bag_) bag_->write("/policy", ros::Time::now(), policy_msg);
  if (certify_) {
    ROS_INFO("evaluator: waiting for the certify service");
    while (ros::ok() && !ros::service::waitForService("certify", ros::Duration(1.0))) {
    }
    certify_client_ = nh_.serviceClient<Certify>("certify");
  }
  rollout_sub_ = nh_.subscribe("rollouts", 1000, &EvaluatorNode::on_rollout, this,
                               ros::TransportHints().tcpNoDelay());
  diagnostics_.setHardwareID("sa_rl");
  diagnostics_.add("evaluator", this, &EvaluatorNode::diagnose);
  diagnostics_timer_ = nh_.createTimer(ros::Duration(1.0),
                                       [this](const ros::TimerEvent&) { diagnostics_.update(); });
  start_ = std::chrono::steady_clock::now();
  ROS_INFO("evaluator: published policy version %lu; waiting for rollouts on %s",
           static_cast<unsigned long>(policy_.version), rollout_sub_.getTopic().c_str());
}

EvaluatorNode::~EvaluatorNode() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (bag_ && bag_->isOpen()) bag_->close();  // an unfinished run keeps its .active file
}

void EvaluatorNode::on_rollout(const Rollout::ConstPtr& msg) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (done_) return;
  algorithms::StepChunk chunk;
  try {
    chunk = chunk_from_msg(*msg);
  } catch (const InputError& e) {
    rejections_.reject("rollout", e.what());
    return;
  }
  if (msg->policy_version != policy_.version ||
      chunk.observations.cols() != policy_.policy.network.input_size()) {
    rejections_.reject("rollout.policy", "a rollout of policy version " +
                                             std::to_string(msg->policy_version) +
                                             " or of other sizes; evaluating version " +
                                             std::to_string(policy_.version));
    return;
  }
  if (bag_) bag_->write("/rollouts", ros::Time::now(), *msg);
  ++rollouts_;
  env_steps_ += static_cast<long>(chunk.steps) * chunk.envs;
  // How far the adversary moved each observation, in the policy's normalized space.
  const nn::Matrix clean = policy_.policy.observation_filter->normalize(chunk.raw_observations);
  for (Eigen::Index r = 0; r < clean.rows(); ++r) {
    const double d = (chunk.observations.row(r) - clean.row(r)).cwiseAbs().maxCoeff();
    max_perturbation_ = std::max(max_perturbation_, d);
    sum_perturbation_ += d;
    // Reservoir sample of clean states for the certificate (a row is copied only when kept).
    ++seen_states_;
    const float* row = clean.row(r).data();
    if (static_cast<int>(sample_.size()) < num_states_) {
      sample_.emplace_back(row, row + clean.cols());
    } else {
      const uint64_t j = rng_.uniform_int(static_cast<uint64_t>(seen_states_));
      if (j < static_cast<uint64_t>(num_states_)) sample_[j].assign(row, row + clean.cols());
    }
  }
  for (size_t e = 0; e < msg->episode_returns.size(); ++e) {
    if (static_cast<int>(returns_.size()) >= episodes_wanted_) break;
    returns_.push_back(msg->episode_returns[e]);
    lengths_.push_back(msg->episode_lengths[e]);
    ROS_INFO("evaluator: episode %zu/%d: return %.2f, length %u", returns_.size(), episodes_wanted_,
             returns_.back(), lengths_.back());
  }
  if (static_cast<int>(returns_.size()) >= episodes_wanted_) {
    done_ = true;
    finish();
  }
}

void EvaluatorNode::finish() {
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double n = static_cast<double>(returns_.size());
  double mean = 0, var = 0;
  for (double r : returns_) mean += r / n;
  for (double r : returns_) var += (r - mean) * (r - mean) / n;
  const double median_return = median(returns_);
  nlohmann::json summary = {
      {"env", env_name_},
      {"checkpoint", checkpoint_},
      {"algorithm", policy_.algorithm},
      {"policy_version", policy_.version},
      {"attack", attack_},
      {"eps", eps_},
      {"seed", seed_},
      {"deterministic", deterministic_},
      {"episodes", returns_.size()},
      {"returns", returns_},
      {"lengths", lengths_},
      {"mean", mean},
      {"std", std::sqrt(var)},
      {"median", median_return},
      {"min", *std::min_element(returns_.begin(), returns_.end())},
      {"max", *std::max_element(returns_.begin(), returns_.end())},
      {"env_steps", env_steps_},
      {"wall_seconds", seconds},
      {"perturbation_linf",
       {{"max", max_perturbation_},
        {"mean", env_steps_ > 0 ? sum_perturbation_ / static_cast<double>(env_steps_) : 0.0}}},
      {"command", command_}};
  summary["certificate"] = nullptr;
  if (certify_ && !sample_.empty()) {
    Certify srv;
    srv.request.kind = "kl";
    srv.request.method = certificate_method_;
    srv.request.eps = certificate_eps_;
    srv.request.batch = static_cast<uint32_t>(sample_.size());
    srv.request.observation_size = static_cast<uint32_t>(sample_.front().size());
    for (const auto& s : sample_)
      srv.request.observations.insert(srv.request.observations.end(), s.begin(), s.end());
    if (certify_client_.call(srv) && srv.response.ok) {
      const Certificate& c = srv.response.certificate;
      summary["certificate"] = {{"kind", c.kind},         {"method", c.method},
                                {"eps", c.eps},           {"num_states", c.num_states},
                                {"mean", number(c.mean)}, {"median", number(c.median)},
                                {"max", number(c.max)},   {"policy_version", c.policy_version}};
      if (bag_) bag_->write("/certificate", ros::Time::now(), c);
    } else {
      ROS_ERROR("evaluator: the certify call failed: %s", srv.response.error.c_str());
      summary["certificate_error"] =
          srv.response.error.empty() ? "the call failed" : srv.response.error;
    }
  }
  if (bag_) {
    bag_->close();
    if (std::rename((bag_path_ + ".active").c_str(), bag_path_.c_str()) != 0) {
      ROS_ERROR("evaluator: could not rename %s.active to %s", bag_path_.c_str(),
                bag_path_.c_str());
    }
    summary["bag"] = bag_path_;
  }
  const std::string path = out_ + "/summary.json";
  write_file_atomically(path, summary.dump(1) + "\n");
  ROS_INFO(
      "evaluator: %zu episodes of policy version %lu under attack %s (eps %g): mean %.2f +- %.2f, "
      "median %.2f; wrote %s",
      returns_.size(), static_cast<unsigned long>(policy_.version), attack_.c_str(), eps_, mean,
      std::sqrt(var), median_return, path.c_str());
  ros::requestShutdown();
}

void EvaluatorNode::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status) {
  rejections_.report(status, "some rollouts were rejected");
  std::lock_guard<std::mutex> lock(mutex_);
  status.add("episodes", returns_.size());
  status.add("episodes_wanted", episodes_wanted_);
  status.add("env_steps", env_steps_);
  status.add("rollouts", rollouts_);
  status.add("policy_version", policy_.version);
}

}  // namespace sa_rl::ros_bridge
