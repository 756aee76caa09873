#include "sa_rl/ros/learner.h"

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "sa_rl/PolicyParams.h"
#include "sa_rl/TrainStats.h"
#include "sa_rl/algorithms/checkpoint.h"
#include "sa_rl/common/atomic_file.h"
#include "sa_rl/common/config.h"
#include "sa_rl/common/error.h"
#include "sa_rl/envs/env.h"

namespace sa_rl::ros_bridge {

LearnerNode::LearnerNode(ros::NodeHandle nh, ros::NodeHandle pnh)
    : nh_(nh), pnh_(pnh), diagnostics_(nh, pnh) {
  route_core_log_to_rosconsole();
  std::string config_path;
  int seed = 0;
  bool resume = false;
  pnh_.param<std::string>("env", env_name_, "InvertedPendulum-v2");
  pnh_.param<std::string>("config", config_path, "");
  pnh_.param("iterations", iterations_, 100);
  pnh_.param("seed", seed, 0);
  pnh_.param<std::string>("checkpoint_dir", checkpoint_dir_, "");
  pnh_.param("checkpoint_every", checkpoint_every_, 10);
  pnh_.param("resume", resume, false);
  pnh_.param("stall_timeout", stall_timeout_, 5.0);
  pnh_.param("exit_when_done", exit_when_done_, false);
  int steps_override = 0;
  pnh_.param("steps_per_iteration", steps_override, 0);
  auto fatal = [](const std::string& what) {
    ROS_FATAL("learner: %s", what.c_str());
    throw InputError(what);
  };
  if (iterations_ < 1) fatal("~iterations: expected an integer >= 1");
  if (seed < 0) fatal("~seed: expected an integer >= 0");
  if (checkpoint_every_ < 1) fatal("~checkpoint_every: expected an integer >= 1");
  if (resume && checkpoint_dir_.empty()) fatal("~resume: needs ~checkpoint_dir");
  if (!(stall_timeout_ > 0)) fatal("~stall_timeout: expected a number of seconds > 0");
  try {
    if (!config_path.empty())
      config_ = algorithms::PpoConfig::from_config(ConfigNode::load_file(config_path));
    const auto env = envs::make_env(env_name_);
    observation_size_ = env->observation_size();
    action_size_ = env->action_size();
  } catch (const InputError& e) {
    fatal(e.what());
  }
  ROS_INFO(
      "learner: ~env = %s, ~config = %s, ~iterations = %d, ~seed = %d, ~checkpoint_dir = '%s', "
      "~checkpoint_every = %d, ~resume = %s; %d steps per iteration",
      env_name_.c_str(), config_path.empty() ? "(built-in defaults)" : config_path.c_str(),
      iterations_, seed, checkpoint_dir_.c_str(), checkpoint_every_, resume ? "true" : "false",
      config_.steps_per_iteration);
  learner_ =
      std::make_unique<algorithms::PpoLearner>(observation_size_, action_size_, config_, seed);
  filter_ = nn::ObservationFilter(observation_size_, config_.observation_clip);
  reward_scaler_ = algorithms::RewardScaler(config_.gamma);
  if (resume) {
    try {
      load(checkpoint_dir_);
      ROS_INFO("learner: resumed from %s at iteration %lu", checkpoint_dir_.c_str(),
               static_cast<unsigned long>(iteration_));
    } catch (const InputError& e) {
      fatal(std::string("~resume: ") + e.what());
    }
  }
  policy_pub_ = nh_.advertise<PolicyParams>("policy", 1, true);
  stats_pub_ = nh_.advertise<TrainStats>("train_stats", 100, true);
  rollout_sub_ = nh_.subscribe("rollouts", 1000, &LearnerNode::on_rollout, this,
                               ros::TransportHints().tcpNoDelay());
  save_srv_ = nh_.advertiseService("save_checkpoint", &LearnerNode::save_service, this);
  load_srv_ = nh_.advertiseService("load_checkpoint", &LearnerNode::load_service, this);
  diagnostics_.setHardwareID("sa_rl");
  diagnostics_.add("learner", this, &LearnerNode::diagnose);
  diagnostics_timer_ = nh_.createTimer(ros::Duration(1.0),
                                       [this](const ros::TimerEvent&) { diagnostics_.update(); });
  training_start_ = iteration_start_ = last_rollout_ = std::chrono::steady_clock::now();
  stall_timer_ =
      nh_.createTimer(ros::Duration(1.0), [this](const ros::TimerEvent&) { check_stall(); });
  publish_policy();
  ROS_INFO("learner: published policy version %lu; waiting for rollouts on %s",
           static_cast<unsigned long>(version_), rollout_sub_.getTopic().c_str());
}

std::string LearnerNode::algorithm_name() const {
  switch (config_.regularizer) {
    case algorithms::Regularizer::kSgld:
      return "sa_ppo_sgld";
    case algorithms::Regularizer::kConvex:
      return "sa_ppo_convex";
    default:
      return "ppo";
  }
}

PolicySnapshot LearnerNode::snapshot() const {
  PolicySnapshot s;
  s.version = version_;
  s.algorithm = algorithm_name();
  s.policy.network = learner_->policy().mean;
  s.policy.log_std = learner_->policy().log_std;
  s.policy.observation_filter = filter_;
  s.value = learner_->value_function();
  return s;
}

void LearnerNode::publish_policy() {
  PolicyParams msg = to_msg(snapshot());
  msg.header.stamp = ros::Time::now();
  policy_pub_.publish(msg);
  last_publish_ = std::chrono::steady_clock::now();
}

void LearnerNode::check_stall() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (iteration_ >= static_cast<uint64_t>(iterations_)) return;
  const auto now = std::chrono::steady_clock::now();
  const double since_rollout = std::chrono::duration<double>(now - last_rollout_).count();
  const double since_publish = std::chrono::duration<double>(now - last_publish_).count();
  // Part of an iteration arrived and then nothing: a chunk was lost. Nothing at all for much
  // longer: every chunk of the version may have been lost. Either way re-issue the policy.
  const bool partial = buffered_steps_ > 0 && since_rollout > stall_timeout_;
  const bool silent = buffered_steps_ == 0 && since_publish > 3 * stall_timeout_ &&
                      since_rollout > 3 * stall_timeout_;
  if (!partial && !silent) return;
  ++stalls_;
  ROS_WARN(
      "learner: iteration %lu stalled with %ld of %d steps from %zu actors; re-issuing the policy "
      "as version %lu",
      static_cast<unsigned long>(iteration_ + 1), buffered_steps_, config_.steps_per_iteration,
      buffer_.size(), static_cast<unsigned long>(version_ + 1));
  buffer_.clear();
  buffered_steps_ = 0;
  ++version_;
  publish_policy();
}

void LearnerNode::on_rollout(const Rollout::ConstPtr& msg) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (iteration_ >= static_cast<uint64_t>(iterations_)) return;  // training is over
  algorithms::StepChunk chunk;
  try {
    chunk = chunk_from_msg(*msg);
  } catch (const InputError& e) {
    rejections_.reject("rollout", e.what());
    return;
  }
  if (static_cast<int>(msg->observation_size) != observation_size_ ||
      static_cast<int>(msg->action_size) != action_size_) {
    rejections_.reject("rollout",
                       "observation/action sizes " + std::to_string(msg->observation_size) + "/" +
                           std::to_string(msg->action_size) + " do not match " + env_name_);
    return;
  }
  if (msg->policy_version != version_) {
    rejections_.reject("stale_rollout", "policy version " + std::to_string(msg->policy_version) +
                                            ", current " + std::to_string(version_));
    return;
  }
  buffered_steps_ += static_cast<long>(chunk.steps) * chunk.envs;
  buffer_[msg->actor_id].push_back(std::move(chunk));
  last_rollout_ = std::chrono::steady_clock::now();
  if (buffered_steps_ >= config_.steps_per_iteration) run_iteration();
}

void LearnerNode::run_iteration() {
  // Raw observations update the filter in actor order, then chunk order (deterministic).
  std::vector<algorithms::PpoBatch> batches;
  double returns = 0;
  unsigned episodes = 0;
  for (auto& [actor, chunks] : buffer_) {
    for (const algorithms::StepChunk& c : chunks) {
      for (const envs::FinishedEpisode& e : c.finished) {
        returns += e.episode_return;
        ++episodes;
      }
    }
    batches.push_back(algorithms::learner_batch(chunks, actor, filter_, reward_scaler_, config_));
  }
  const algorithms::PpoBatch batch = algorithms::concatenate(batches);
  const auto update_start = std::chrono::steady_clock::now();
  const algorithms::PpoStats stats =
      learner_->update(batch, static_cast<double>(iteration_) / iterations_, 1.0 / iterations_);
  const auto now = std::chrono::steady_clock::now();
  env_steps_ += static_cast<uint64_t>(buffered_steps_);
  ++iteration_;
  ++version_;
  const double seconds = std::chrono::duration<double>(now - iteration_start_).count();
  TrainStats s;
  s.header.stamp = ros::Time::now();
  s.iteration = iteration_;
  s.policy_version = version_;
  s.env_steps = env_steps_;
  s.steps_per_second = buffered_steps_ / std::max(seconds, 1e-9);
  s.mean_return = episodes > 0 ? returns / episodes : std::nan("");
  s.episodes = episodes;
  s.policy_loss = stats.policy_loss;
  s.value_loss = stats.value_loss;
  s.entropy = stats.entropy;
  s.approx_kl = stats.approx_kl;
  s.clip_fraction = stats.clip_fraction;
  s.update_seconds = std::chrono::duration<double>(now - update_start).count();
  s.sa_regularizer = stats.regularizer;
  s.sa_eps = stats.robust_eps;
  s.sa_seconds = stats.regularizer_seconds;
  stats_pub_.publish(s);
  const double elapsed = std::chrono::duration<double>(now - training_start_).count();
  const double eta = elapsed / iteration_ * (iterations_ - static_cast<double>(iteration_));
  const std::string sa = config_.regularizer == algorithms::Regularizer::kNone
                             ? std::string()
                             : ", SA regularizer " + std::to_string(stats.regularizer) +
                                   " at eps " + std::to_string(stats.robust_eps);
  ROS_INFO(
      "learner: iteration %lu/%d, %lu env steps, %.0f steps/s, mean return %.1f (%u episodes)%s, "
      "ETA %.0f s",
      static_cast<unsigned long>(iteration_), iterations_, static_cast<unsigned long>(env_steps_),
      s.steps_per_second, s.mean_return, episodes, sa.c_str(), eta);
  buffer_.clear();
  buffered_steps_ = 0;
  if (!checkpoint_dir_.empty() &&
      (iteration_ % checkpoint_every_ == 0 || iteration_ == static_cast<uint64_t>(iterations_))) {
    try {
      save(checkpoint_dir_);
    } catch (const std::exception& e) {
      ROS_ERROR("learner: checkpoint failed: %s", e.what());
    }
  }
  if (iteration_ < static_cast<uint64_t>(iterations_)) {
    publish_policy();
  } else {
    ROS_INFO("learner: done after %d iterations (%.1f s)", iterations_, elapsed);
    publish_policy();
    if (exit_when_done_) {
      // A moment for the certifier and a recorder to take the final version, then end the run.
      exit_timer_ = nh_.createTimer(
          ros::Duration(2.0), [](const ros::TimerEvent&) { ros::requestShutdown(); }, true);
    }
  }
  iteration_start_ = std::chrono::steady_clock::now();
}

namespace {

nlohmann::json adam_to_json(const nn::Adam& adam) {
  return {{"steps", adam.steps()}, {"m", adam.first_moment()}, {"v", adam.second_moment()}};
}

void adam_from_json(const nlohmann::json& j, nn::Adam& adam, const std::string& where) {
  try {
    auto m = j.at("m").get<std::vector<float>>();
    auto v = j.at("v").get<std::vector<float>>();
    if (m.size() != adam.first_moment().size() || v.size() != m.size())
      throw InputError(where + ": optimizer moments of the wrong size");
    adam.restore(std::move(m), std::move(v), j.at("steps").get<long>());
  } catch (const nlohmann::json::exception& e) {
    throw InputError(where + ": " + e.what());
  }
}

}  // namespace

std::string LearnerNode::save(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw InputError("cannot create " + dir + ": " + ec.message());
  nn::NetworkFile policy;
  policy.network = learner_->policy().mean;
  policy.log_std = learner_->policy().log_std;
  policy.observation_filter = filter_;
  nn::NetworkFile value;
  value.network = learner_->value_function();
  // Each file is atomic; state.json last, so a checkpoint is complete once it names the version.
  nn::save_network_file(dir + "/policy.json", policy);
  nn::save_network_file(dir + "/value.json", value);
  const auto optimizers = learner_->optimizers();
  const nlohmann::json optimizer = {{"policy", adam_to_json(*optimizers[0])},
                                    {"log_std", adam_to_json(*optimizers[1])},
                                    {"value", adam_to_json(*optimizers[2])}};
  write_file_atomically(dir + "/optimizer.json", optimizer.dump() + "\n");
  const algorithms::RewardScaler::State rs = reward_scaler_.state();
  nlohmann::json returns = nlohmann::json::array();
  for (const auto& [key, g] : rs.returns) returns.push_back({key.first, key.second, g});
  nlohmann::json state = {
      {"version", version_},
      {"iteration", iteration_},
      {"env_steps", env_steps_},
      {"env", env_name_},
      {"algorithm", algorithm_name()},
      {"reward_scaler",
       {{"count", rs.count}, {"mean", rs.mean}, {"m2", rs.m2}, {"returns", returns}}}};
  write_file_atomically(dir + "/state.json", state.dump(1) + "\n");
  return dir;
}

void LearnerNode::load(const std::string& dir) {
  const algorithms::Checkpoint checkpoint = algorithms::read_checkpoint(dir);
  const nlohmann::json& state = checkpoint.state;
  const nn::NetworkFile& policy = checkpoint.policy.policy;
  nlohmann::json optimizer;
  try {
    optimizer = nlohmann::json::parse(read_file(dir + "/optimizer.json"));
  } catch (const nlohmann::json::exception&) {
    throw InputError(dir + "/optimizer.json: not valid JSON");
  }
  if (!state.contains("iteration") || !state.contains("env_steps"))
    throw InputError(dir + "/state.json: expected version, iteration and env_steps");
  if (!checkpoint.env.empty() && checkpoint.env != env_name_)
    throw InputError(dir + ": a checkpoint of " + checkpoint.env + ", not " + env_name_);
  if (!checkpoint.policy.value) throw InputError(dir + "/value.json: missing");
  learner_->restore({policy.network, policy.log_std}, *checkpoint.policy.value);
  const auto optimizers = learner_->optimizers();
  const std::string where = dir + "/optimizer.json";
  if (!optimizer.contains("policy") || !optimizer.contains("log_std") ||
      !optimizer.contains("value"))
    throw InputError(where + ": expected policy, log_std and value");
  adam_from_json(optimizer["policy"], *optimizers[0], where);
  adam_from_json(optimizer["log_std"], *optimizers[1], where);
  adam_from_json(optimizer["value"], *optimizers[2], where);
  if (state.contains("reward_scaler")) {
    try {
      const nlohmann::json& j = state["reward_scaler"];
      algorithms::RewardScaler::State rs;
      rs.count = j.at("count").get<uint64_t>();
      rs.mean = j.at("mean").get<double>();
      rs.m2 = j.at("m2").get<double>();
      for (const auto& r : j.at("returns"))
        rs.returns.push_back(
            {{r.at(0).get<uint32_t>(), r.at(1).get<int>()}, r.at(2).get<double>()});
      reward_scaler_.restore(rs);
    } catch (const std::exception& e) {
      throw InputError(dir + "/state.json: reward_scaler: " + e.what());
    }
  }
  if (policy.observation_filter) filter_ = *policy.observation_filter;
  filter_.set_frozen(false);
  version_ = checkpoint.policy.version;
  iteration_ = state["iteration"].get<uint64_t>();
  env_steps_ = state["env_steps"].get<uint64_t>();
}

bool LearnerNode::save_service(SaveCheckpoint::Request& req, SaveCheckpoint::Response& res) {
  std::lock_guard<std::mutex> lock(mutex_);
  const std::string dir = req.path.empty() ? checkpoint_dir_ : req.path;
  if (dir.empty()) {
    res.ok = false;
    res.error = "no path given and no ~checkpoint_dir set";
    return true;
  }
  try {
    res.path = save(dir);
    res.ok = true;
    res.policy_version = version_;
  } catch (const std::exception& e) {
    res.ok = false;
    res.error = e.what();
  }
  return true;
}

bool LearnerNode::load_service(LoadCheckpoint::Request& req, LoadCheckpoint::Response& res) {
  std::lock_guard<std::mutex> lock(mutex_);
  try {
    load(req.path.empty() ? checkpoint_dir_ : req.path);
    buffer_.clear();
    buffered_steps_ = 0;
    res.ok = true;
    res.policy_version = version_;
    publish_policy();
  } catch (const std::exception& e) {
    res.ok = false;
    res.error = e.what();
  }
  return true;
}

void LearnerNode::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status) {
  rejections_.report(status, "some rollouts were rejected");
  std::lock_guard<std::mutex> lock(mutex_);
  status.add("iteration", iteration_);
  status.add("policy_version", version_);
  status.add("env_steps", env_steps_);
  status.add("buffered_steps", buffered_steps_);
  status.add("actors_this_iteration", buffer_.size());
  status.add("stalled_iterations", stalls_);
}

}  // namespace sa_rl::ros_bridge
