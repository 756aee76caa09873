#include "sa_rl/ros/evaluator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>

#include "sa_rl/Certify.h"
#include "sa_rl/PolicyParams.h"
#include "sa_rl/algorithms/collectors.h"
#include "sa_rl/algorithms/checkpoint.h"
#include "sa_rl/bounds/bounds.h"
#include "sa_rl/common/atomic_file.h"
#include "sa_rl/common/config.h"
#include "sa_rl/attacks/attack.h"
#include "sa_rl/common/error.h"
#include "sa_rl/common/stats.h"
#include "sa_rl/envs/env.h"
#include "sa_rl/ros/process.h"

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
  pnh_.param("certify_timeout", certify_timeout_, 30.0);
  pnh_.param("rollout_timeout", rollout_timeout_, 60.0);
  pnh_.param<std::string>("state_stats", state_stats_, "");
  auto fatal = [](const std::string& what) {
    ROS_FATAL("evaluator: %s", what.c_str());
    throw InputError(what);
  };
  try {
    auth_ = GraphAuth::from_params(pnh_);
  } catch (const InputError& e) {
    fatal(e.what());
  }
  if (checkpoint_.empty()) fatal("~checkpoint: required (a directory written by the learner)");
  if (out_.empty()) fatal("~out: required (the directory of summary.json)");
  if (episodes_wanted_ < 1) fatal("~episodes: expected an integer >= 1");
  try {
    attacks::check_attack_name(attack_, "~attack");
  } catch (const InputError& e) {
    fatal(e.what());
  }
  if (num_states_ < 1) fatal("~num_states: expected an integer >= 1");
  if (seed_ < 0) fatal("~seed: expected an integer >= 0");
  if (!(eps_ >= 0) || !std::isfinite(eps_)) fatal("~eps: expected a finite number >= 0");
  if (certificate_eps_ < 0) certificate_eps_ = eps_ > 0 ? eps_ : 0.075;
  if (!(certify_timeout_ > 0)) fatal("~certify_timeout: expected a number of seconds > 0");
  if (!(rollout_timeout_ > 0)) fatal("~rollout_timeout: expected a number of seconds > 0");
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
    const int outputs = env->num_actions() > 0 ? env->num_actions() : env->action_size();
    if (env->observation_size() != policy_.policy.input_size() ||
        outputs != policy_.policy.output_size()) {
      fatal("~checkpoint: its policy does not fit " + env_name_ + "'s observations and actions");
    }
  } catch (const InputError& e) {
    fatal(std::string("~env: ") + e.what());
  }
  if (!policy_.policy.observation_filter && !is_deterministic(policy_))
    fatal("~checkpoint: policy.json has no observation filter");
  if (!state_stats_.empty()) {
    // DDPG: the per-dimension std that scales eps (the reference's data_config), measured on a
    // trained agent after this one may have been trained without it.
    try {
      const ConfigNode stats = ConfigNode::load_file(state_stats_);
      auto floats = [&](const char* key, size_t n, bool required) {
        std::vector<float> v;
        if (!stats.has(key)) {
          if (required) stats[key];  // throws naming the missing key
          return v;
        }
        const ConfigNode list = stats[key].as_sequence();
        if (list.size() != n) stats[key].fail("expected " + std::to_string(n) + " values");
        for (size_t i = 0; i < n; ++i) {
          const double x = list[i].as_double();
          if (!(x >= 0) || !std::isfinite(x)) list[i].fail("expected a finite number >= 0");
          v.push_back(static_cast<float>(x));
        }
        return v;
      };
      policy_.policy.eps_scale =
          floats("state_std", static_cast<size_t>(policy_.policy.input_size()), true);
      std::vector<float> action_std =
          floats("action_std", static_cast<size_t>(policy_.policy.output_size()), false);
      for (float& a : action_std) a = std::max(a, 1e-6f);  // MAD divides by it
      if (!action_std.empty()) policy_.policy.action_scale = action_std;
    } catch (const InputError& e) {
      fatal(std::string("~state_stats: ") + e.what());
    }
  }
  std::error_code ec;
  std::filesystem::create_directories(out_, ec);
  if (ec) fatal("~out: cannot create " + out_ + ": " + ec.message());
  // A result of an earlier run in this directory must not pass for this run's.
  std::filesystem::remove(out_ + "/failure.json", ec);
  if (std::filesystem::exists(out_ + "/summary.json"))
    std::filesystem::rename(out_ + "/summary.json", out_ + "/summary.previous.json", ec);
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
  auth_.sign(policy_msg, policy_pub_.getTopic());
  policy_pub_.publish(policy_msg);
  if (bag_) bag_->write("/policy", ros::Time::now(), policy_msg);
  if (certify_) certify_client_ = std::make_unique<DeadlineClient<Certify>>(nh_, "certify", false);
  rollouts_topic_ = nh_.resolveName("rollouts");
  status_topic_ = nh_.resolveName("actor_status");
  certify_service_ = nh_.resolveName("certify");
  rollout_sub_ = nh_.subscribe("rollouts", 1000, &EvaluatorNode::on_rollout, this,
                               ros::TransportHints().tcpNoDelay());
  status_sub_ = nh_.subscribe("actor_status", 100, &EvaluatorNode::on_status, this);
  last_rollout_ = std::chrono::steady_clock::now();
  progress_timer_ = nh_.createWallTimer(ros::WallDuration(0.5),
                                        [this](const ros::WallTimerEvent&) { check_progress(); });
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
  if (!auth_.check(*msg, rollouts_topic_, rejections_)) return;
  try {
    take_rollout(*msg);
  } catch (const std::exception& e) {
    rejections_.reject("exception.rollout", e.what());
  }
}

void EvaluatorNode::on_status(const ActorStatus::ConstPtr& msg) {
  if (!auth_.check(*msg, status_topic_, rejections_)) return;
  std::lock_guard<std::mutex> lock(mutex_);
  if (done_ || msg->state != "failed") return;
  fail("actor " + std::to_string(msg->actor_id) + " failed: " + msg->error);
}

void EvaluatorNode::check_progress() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (done_) return;
  const double silent =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - last_rollout_).count();
  if (silent > rollout_timeout_) {
    fail("no rollout for " + std::to_string(silent) + " s (~rollout_timeout " +
         std::to_string(rollout_timeout_) + " s): is an actor running?");
  }
}

void EvaluatorNode::fail(const std::string& why) {
  done_ = true;
  ROS_FATAL("evaluator: %s; no summary.json is written", why.c_str());
  const nlohmann::json failure = {{"failed", why},
                                  {"env", env_name_},
                                  {"checkpoint", checkpoint_},
                                  {"attack", attack_},
                                  {"eps", eps_},
                                  {"seed", seed_},
                                  {"episodes_wanted", episodes_wanted_},
                                  {"episodes_done", order_ ? order_->finished() : 0},
                                  {"env_steps", env_steps_},
                                  {"perturbed_steps", perturbed_steps_},
                                  {"perturb_failures", unperturbed_steps_},
                                  {"rejected", rejections_.counts()},
                                  {"command", command_}};
  try {
    write_file_atomically(out_ + "/failure.json", failure.dump(1) + "\n");
  } catch (const std::exception& e) {
    ROS_ERROR("evaluator: could not write failure.json: %s", e.what());
  }
  if (bag_ && bag_->isOpen()) bag_->close();  // stays .active: not a finished recording
  request_exit(3);
}

void EvaluatorNode::take_rollout(const Rollout& msg) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (done_) return;
  algorithms::StepChunk chunk;
  try {
    chunk = chunk_from_msg(msg);
  } catch (const InputError& e) {
    rejections_.reject("rollout", e.what());
    return;
  }
  if (msg.policy_version != policy_.version ||
      chunk.observations.cols() != policy_.policy.input_size()) {
    rejections_.reject("rollout.policy", "a rollout of policy version " +
                                             std::to_string(msg.policy_version) +
                                             " or of other sizes; evaluating version " +
                                             std::to_string(policy_.version));
    return;
  }
  // Episodes are counted in the order they start, so the stream must be whole from its start:
  // one actor process, every chunk in sequence from 0, one copy count.
  size_t ended_steps = 0;
  for (size_t r = 0; r < chunk.terminated.size(); ++r)
    ended_steps += chunk.terminated[r] != 0 || chunk.truncated[r] != 0 ? 1 : 0;
  if (ended_steps != chunk.finished.size()) {
    rejections_.reject("rollout.episodes",
                       std::to_string(ended_steps) + " steps end an episode but the chunk lists " +
                           std::to_string(chunk.finished.size()) + " finished episodes");
    return;
  }
  if (!order_) {
    if (msg.sequence != 0) {
      fail("the first rollout is chunk " + std::to_string(msg.sequence) + " of actor " +
           std::to_string(msg.actor_id) + ": its episodes' starts are unknown");
      return;
    }
    stream_actor_ = msg.actor_id;
    stream_epoch_ = msg.actor_epoch;
    order_.emplace(chunk.envs, episodes_wanted_);
  } else if (msg.actor_id != stream_actor_ || msg.actor_epoch != stream_epoch_ ||
             msg.sequence != next_sequence_ || chunk.envs != order_copies_) {
    fail("rollout chunk " + std::to_string(msg.sequence) + " of actor " +
         std::to_string(msg.actor_id) + " (epoch " + std::to_string(msg.actor_epoch) + ", " +
         std::to_string(chunk.envs) + " copies) does not follow chunk " +
         std::to_string(next_sequence_ - 1) + " of actor " + std::to_string(stream_actor_) +
         " (epoch " + std::to_string(stream_epoch_) + ", " + std::to_string(order_copies_) +
         " copies): a lost chunk or a second actor");
    return;
  }
  order_copies_ = chunk.envs;
  next_sequence_ = msg.sequence + 1;
  last_rollout_ = std::chrono::steady_clock::now();
  // Under attack, a step counts only if the adversary answered for it.
  if (attack_ != "none") {
    long unperturbed = 0;
    for (uint8_t p : msg.perturbed) unperturbed += p == 0 ? 1 : 0;
    perturbed_steps_ += static_cast<long>(msg.perturbed.size()) - unperturbed;
    if (unperturbed > 0) {
      unperturbed_steps_ += unperturbed;
      fail(std::to_string(unperturbed) + " steps of a rollout were not perturbed under attack " +
           attack_);
      return;
    }
  }
  if (bag_) bag_->write("/rollouts", ros::Time::now(), msg);
  ++rollouts_;
  env_steps_ += static_cast<long>(chunk.steps) * chunk.envs;
  // How far the adversary moved each observation, in the policy's normalized space.
  // What the policy would see unperturbed: normalized (PPO), or the raw state (DDPG).
  const nn::Matrix clean =
      policy_.policy.observation_filter
          ? policy_.policy.observation_filter->normalize(chunk.raw_observations)
          : chunk.raw_observations;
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
  // Episodes end where a copy's step is terminated or truncated; the chunk lists them in that
  // (step, copy) order.
  size_t next_finished = 0;
  for (size_t r = 0; r < chunk.terminated.size(); ++r) {
    const int copy = static_cast<int>(r % static_cast<size_t>(chunk.envs));
    const bool ended = chunk.terminated[r] != 0 || chunk.truncated[r] != 0;
    envs::FinishedEpisode e;
    if (ended) {
      e = chunk.finished[next_finished++];
      ROS_INFO("evaluator: episode %d finished (copy %d): return %.2f, length %d",
               order_->finished() + 1, copy, e.episode_return, e.length);
    }
    order_->step(copy, ended, e);
  }
  if (order_->complete()) {
    for (const envs::FinishedEpisode& e : order_->episodes()) {
      returns_.push_back(e.episode_return);
      lengths_.push_back(static_cast<uint32_t>(e.length));
    }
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
      {"state_stats", state_stats_},
      {"eps_scaled", !policy_.policy.eps_scale.empty()},
      {"episodes", returns_.size()},
      {"returns", returns_},
      {"lengths", lengths_},
      {"mean", mean},
      {"std", std::sqrt(var)},
      {"median", median_return},
      {"min", *std::min_element(returns_.begin(), returns_.end())},
      {"max", *std::max_element(returns_.begin(), returns_.end())},
      {"env_steps", env_steps_},
      {"env_copies", order_copies_},
      {"episodes_finished", order_->finished()},
      {"perturbed_steps", perturbed_steps_},
      {"perturb_failures", unperturbed_steps_},
      {"wall_seconds", seconds},
      {"perturbation_linf",
       {{"max", max_perturbation_},
        {"mean", env_steps_ > 0 ? sum_perturbation_ / static_cast<double>(env_steps_) : 0.0}}},
      {"command", command_}};
  summary["certificate"] = nullptr;
  if (certify_ && is_recurrent(policy_)) {
    // Said in the result, not an error: no sound bound of an LSTM step is implemented.
    summary["certificate_error"] =
        "not computed: a recurrent_gaussian policy (no sound bound of an LSTM step over its "
        "state is implemented)";
  } else if (certify_) {
    std::string error;
    summary["certificate"] = certify(&error);
    if (!error.empty()) {
      ROS_ERROR("evaluator: no certificate: %s", error.c_str());
      summary["certificate_error"] = error;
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

nlohmann::json EvaluatorNode::certify(std::string* error) {
  if (sample_.empty()) {
    *error = "no states to certify";
    return nullptr;
  }
  if (!certify_client_->wait_for_service(certify_timeout_)) {
    *error = "the certify service did not come up within " + std::to_string(certify_timeout_) +
             " s (~certify_timeout)";
    return nullptr;
  }
  Certify srv;
  // DQN: the certified action rate by IBP, as the reference certifies (and reports "rate").
  const bool q_policy = is_q_policy(policy_);
  srv.request.kind = algorithms::certificate_kind(policy_.kind);
  srv.request.method = q_policy ? "ibp" : certificate_method_;
  srv.request.eps = certificate_eps_;
  srv.request.batch = static_cast<uint32_t>(sample_.size());
  srv.request.observation_size = static_cast<uint32_t>(sample_.front().size());
  for (const auto& s : sample_)
    srv.request.observations.insert(srv.request.observations.end(), s.begin(), s.end());
  // A short evaluation can end before the certifier has the latched policy: it refuses with
  // "no policy received yet" until then, so ask again within the deadline.
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(certify_timeout_);
  while (true) {
    const double left =
        std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
    srv.response = Certify::Response();
    auth_.sign_request(srv.request, certify_service_);  // each call afresh: its own counter
    const std::vector<uint8_t> sent = srv.request.auth.tag;
    if (!certify_client_->call(srv, std::max(left, 0.1), error)) return nullptr;
    if (!auth_.check_response(srv.response, sent, certify_service_, error)) return nullptr;
    if (srv.response.ok) break;
    if (srv.response.error.rfind("no policy received yet", 0) != 0 ||
        std::chrono::steady_clock::now() + std::chrono::milliseconds(200) > deadline) {
      *error = "the certifier refused: " + srv.response.error;
      return nullptr;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  const Certificate& c = srv.response.certificate;
  if (c.policy_version != policy_.version) {
    *error = "the certifier certified policy version " + std::to_string(c.policy_version) +
             ", not the evaluated " + std::to_string(policy_.version);
    return nullptr;
  }
  if (bag_) bag_->write("/certificate", ros::Time::now(), c);
  nlohmann::json j = {{"kind", c.kind},         {"method", c.method},
                      {"eps", c.eps},           {"num_states", c.num_states},
                      {"mean", number(c.mean)}, {"median", number(c.median)},
                      {"max", number(c.max)},   {"policy_version", c.policy_version}};
  if (c.kind == "dqn") j["rate"] = number(c.mean);
  if (c.kind == "action") {
    j["l1"] = number(c.action_l1);
    j["l2"] = number(c.action_l2);
    j["linf"] = number(c.action_linf);
    j["range"] = number(c.action_range);
  }
  return j;
}

void EvaluatorNode::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status) {
  rejections_.report(status, "some rollouts were rejected");
  auth_.report(status);
  std::lock_guard<std::mutex> lock(mutex_);
  status.add("episodes_finished", order_ ? order_->finished() : 0);
  status.add("episodes_wanted", episodes_wanted_);
  status.add("env_steps", env_steps_);
  status.add("rollouts", rollouts_);
  status.add("policy_version", policy_.version);
  status.add("perturbed_steps", perturbed_steps_);
  status.add("perturb_failures", unperturbed_steps_);
}

}  // namespace sa_rl::ros_bridge
