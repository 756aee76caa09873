#include "sa_rl/ros/learner.h"

#include <algorithm>
#include <chrono>
#include <filesystem>

#include "sa_rl/PolicyParams.h"
#include "sa_rl/StepCredits.h"
#include "sa_rl/TrainStats.h"
#include "sa_rl/attacks/attack.h"
#include "sa_rl/common/config.h"
#include "sa_rl/common/error.h"
#include "sa_rl/ros/conversions.h"
#include "sa_rl/ros/process.h"

namespace sa_rl::ros_bridge {
namespace {

// ~config: a missing file is named with the configs that exist beside it, before any work.
ConfigNode load_algorithm_config(const std::string& path, const algorithms::AlgorithmInfo& info) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    const fs::path dir = fs::path(path).parent_path();
    std::vector<std::string> names;
    for (const auto& entry : fs::directory_iterator(dir, ec))
      if (entry.path().extension() == ".yaml") names.push_back(entry.path().stem().string());
    std::sort(names.begin(), names.end());
    std::string there;
    for (size_t i = 0; i < names.size(); ++i) there += (i > 0 ? ", " : "") + names[i];
    throw InputError("~config: " + path + ": no such file; " +
                     (names.empty() ? dir.string() + " holds no config"
                                    : "the configs in " + dir.string() + " are for " + there) +
                     " (algorithm " + info.name + ", " + algorithms::family_name(info.family) +
                     ")");
  }
  return ConfigNode::load_file(path);
}

}  // namespace

void LearnerNode::fatal(const std::string& what) {
  ROS_FATAL("learner: %s", what.c_str());
  throw InputError(what);
}

LearnerNode::LearnerNode(ros::NodeHandle nh, ros::NodeHandle pnh)
    : nh_(nh), pnh_(pnh), diagnostics_(nh, pnh) {
  route_core_log_to_rosconsole();
  // ---- parameters ----
  std::string algorithm, config_path, training_attack, victim_kind;
  int iterations = 100, seed = 0, steps_override = 0, total_steps = 0, start_after = 0;
  bool resume = false;
  double training_attack_eps = 0, training_attack_ratio = 1;
  algorithms::TrainerSetup setup;
  algorithms::CoordinatorSettings settings;
  pnh_.param<std::string>("algorithm", algorithm, "ppo");
  pnh_.param<std::string>("env", setup.env, "InvertedPendulum-v2");
  pnh_.param<std::string>("config", config_path, "");
  pnh_.param("iterations", iterations, 100);
  pnh_.param("seed", seed, 0);
  pnh_.param("steps_per_iteration", steps_override, 0);
  pnh_.param("total_steps", total_steps, 0);
  pnh_.param<std::string>("checkpoint_dir", settings.checkpoint_dir, "");
  pnh_.param("checkpoint_every", settings.checkpoint_every, 1);
  pnh_.param("resume", resume, false);
  pnh_.param("stall_timeout", settings.stall_timeout, 5.0);
  pnh_.param("actor_timeout", settings.actor_timeout, 2.0);
  pnh_.param("credits_interval", settings.credits_interval, 0.002);
  pnh_.param("start_after_subscribers", start_after, 0);
  pnh_.param("start_timeout", settings.start_timeout, 60.0);
  pnh_.param("allow_any_checkpoint_path", allow_any_checkpoint_path_, false);
  pnh_.param("exit_when_done", exit_when_done_, false);
  // Recorded in the checkpoint: the actors' attack during training (the adversarially trained
  // baselines), so that results never count such a run as a vanilla one.
  pnh_.param<std::string>("training_attack", training_attack, "none");
  pnh_.param("training_attack_eps", training_attack_eps, 0.0);
  pnh_.param("training_attack_ratio", training_attack_ratio, 1.0);
  pnh_.param<std::string>("victim", setup.victim.victim, "");
  pnh_.param("victim_eps", setup.victim.eps, 0.0);
  pnh_.param("victim_deterministic", setup.victim.deterministic_victim, true);
  pnh_.param<std::string>("victim_kind", victim_kind, "sa_rl");
  if (seed < 0) fatal("~seed: expected an integer >= 0");
  try {
    settings.check();
  } catch (const InputError& e) {
    fatal(e.what());
  }
  if (resume && settings.checkpoint_dir.empty()) fatal("~resume: needs ~checkpoint_dir");
  if (start_after < 0)
    fatal("~start_after_subscribers: expected an integer >= 0 (0: admit actors at once)");
  setup.seed = static_cast<uint64_t>(seed);
  setup.iterations = iterations;
  setup.steps_per_iteration = steps_override;
  setup.total_steps = total_steps;
  settings.learner_epoch = draw_process_epoch();
  if (start_after > 0) {
    settings.ready_to_start = [this, start_after] {
      return stats_pub_.getNumSubscribers() >= static_cast<uint32_t>(start_after);
    };
    settings.start_condition = "~start_after_subscribers = " + std::to_string(start_after) +
                               " (subscribers on " + nh_.resolveName("train_stats") + ")";
  }
  // ---- the trainer, its coordinator and the resumed state, before anything is served ----
  try {
    attacks::check_attack_name(training_attack, "~training_attack");
    setup.victim.kind = algorithms::parse_adversary_kind(victim_kind, "~victim_kind");
    if (training_attack != "none")
      setup.training_attack = {{"attack", training_attack},
                               {"eps", training_attack_eps},
                               {"ratio", training_attack_ratio}};
    const algorithms::AlgorithmInfo& info = algorithms::find_algorithm(algorithm, "~algorithm");
    if (!config_path.empty()) setup.config = load_algorithm_config(config_path, info);
    std::unique_ptr<algorithms::Trainer> trainer = info.make(setup);
    ROS_INFO(
        "learner: ~algorithm = %s (%s), ~env = %s, ~config = %s, ~iterations = %d, ~seed = %d, "
        "~checkpoint_dir = '%s', ~checkpoint_every = %d, ~resume = %s, ~stall_timeout = %g s, "
        "~actor_timeout = %g s, ~allow_any_checkpoint_path = %s, ~start_after_subscribers = %d, "
        "~start_timeout = %g s, ~credits_interval = %g s",
        algorithm.c_str(), algorithms::family_name(trainer->family()), setup.env.c_str(),
        setup.config_name().c_str(), iterations, seed, settings.checkpoint_dir.c_str(),
        settings.checkpoint_every, resume ? "true" : "false", settings.stall_timeout,
        settings.actor_timeout, allow_any_checkpoint_path_ ? "true" : "false", start_after,
        settings.start_timeout, settings.credits_interval);
    if (!setup.victim.victim.empty())
      ROS_INFO(
          "learner: training the adversary (~victim_kind = %s) of ~victim = %s at ~victim_eps = "
          "%g (victim %s)",
          algorithms::adversary_kind_name(setup.victim.kind), setup.victim.victim.c_str(),
          setup.victim.eps, setup.victim.deterministic_victim ? "deterministic" : "stochastic");
    ROS_INFO("learner: %s", trainer->describe().c_str());
    coordinator_ = algorithms::LearnerCoordinator::make(std::move(trainer), settings, *this);
    if (resume) {
      try {
        coordinator_->load(settings.checkpoint_dir);
      } catch (const InputError& e) {
        throw InputError(std::string("~resume: ") + e.what());
      }
      const algorithms::TrainingProgress p = coordinator_->progress();
      ROS_INFO("learner: resumed from %s at version %lu, %lu env steps",
               settings.checkpoint_dir.c_str(), static_cast<unsigned long>(p.version),
               static_cast<unsigned long>(p.env_steps));
    }
  } catch (const InputError& e) {
    fatal(e.what());
  }
  try {
    auth_ = GraphAuth::from_params(pnh_);
  } catch (const InputError& e) {
    fatal(e.what());
  }
  // ---- the graph ----
  rollouts_topic_ = nh_.resolveName("rollouts");
  status_topic_ = nh_.resolveName("actor_status");
  save_service_name_ = nh_.resolveName("save_checkpoint");
  load_service_name_ = nh_.resolveName("load_checkpoint");
  policy_pub_ = nh_.advertise<PolicyParams>("policy", 1, true);
  stats_pub_ = nh_.advertise<TrainStats>("train_stats", 100, true);
  if (coordinator_->family() == algorithms::Family::kOffPolicy)
    credits_pub_ = nh_.advertise<StepCredits>("step_credits", 10, true);
  rollout_sub_ = nh_.subscribe("rollouts", 1000, &LearnerNode::on_rollout, this,
                               ros::TransportHints().tcpNoDelay());
  status_sub_ = nh_.subscribe("actor_status", 100, &LearnerNode::on_status, this);
  save_srv_ = nh_.advertiseService("save_checkpoint", &LearnerNode::save_service, this);
  load_srv_ = nh_.advertiseService("load_checkpoint", &LearnerNode::load_service, this);
  diagnostics_.setHardwareID("sa_rl");
  diagnostics_.add("learner", this, &LearnerNode::diagnose);
  diagnostics_timer_ = nh_.createTimer(ros::Duration(1.0),
                                       [this](const ros::TimerEvent&) { diagnostics_.update(); });
  actors_timer_ = nh_.createWallTimer(ros::WallDuration(0.25), [this](const ros::WallTimerEvent&) {
    try {
      coordinator_->check_actors(algorithms::LearnerCoordinator::Clock::now());
    } catch (const std::exception& e) {
      rejections_.reject("exception.check_actors", e.what());
    }
  });
  coordinator_->start();
  const algorithms::TrainingProgress p = coordinator_->progress();
  ROS_INFO("learner: epoch %lu, published policy version %lu; waiting for actors on %s%s",
           static_cast<unsigned long>(settings.learner_epoch),
           static_cast<unsigned long>(p.version), status_sub_.getTopic().c_str(),
           start_after > 0 ? " once train_stats has ~start_after_subscribers subscribers" : "");
}

LearnerNode::~LearnerNode() {
  // The coordinator's threads stop and the checkpoint under way is written before the
  // publishers they use go.
  if (coordinator_) coordinator_->stop();
}

void LearnerNode::publish_policy(const algorithms::PolicySnapshot& policy, uint64_t learner_epoch,
                                 const std::vector<algorithms::Grant>& grants) {
  PolicyParams msg = to_msg(policy);
  msg.header.stamp = ros::Time::now();
  msg.learner_epoch = learner_epoch;
  set_grants(msg, grants);
  auth_.sign(msg, policy_pub_.getTopic());
  policy_pub_.publish(msg);
}

void LearnerNode::publish_credits(
    uint64_t learner_epoch, const std::vector<std::pair<algorithms::StreamId, int64_t>>& credits) {
  StepCredits msg;
  msg.header.stamp = ros::Time::now();
  msg.learner_epoch = learner_epoch;
  for (const auto& [stream, credit] : credits) {
    msg.actor_ids.push_back(stream.actor);
    msg.actor_epochs.push_back(stream.epoch);
    msg.allowed_steps.push_back(static_cast<uint64_t>(credit));
  }
  auth_.sign(msg, credits_pub_.getTopic());
  credits_pub_.publish(msg);
}

void LearnerNode::publish_report(const algorithms::TrainingReport& report) {
  TrainStats msg = to_msg(report);
  msg.header.stamp = ros::Time::now();
  auth_.sign(msg, stats_pub_.getTopic());
  stats_pub_.publish(msg);
}

void LearnerNode::reject(const std::string& kind, const std::string& why) {
  rejections_.reject(kind, why);
}

void LearnerNode::finished() {
  if (!exit_when_done_) return;
  // A moment for the certifier and a recorder to take the final version, then end the run.
  exit_timer_ = nh_.createTimer(
      ros::Duration(2.0), [](const ros::TimerEvent&) { ros::requestShutdown(); }, true);
}

void LearnerNode::failed(int code, const std::string& why) {
  ROS_FATAL("learner: %s", why.c_str());
  request_exit(code);
}

void LearnerNode::on_status(const ActorStatus::ConstPtr& msg) {
  if (!auth_.check(*msg, status_topic_, rejections_)) return;
  try {
    algorithms::ActorReport report;
    report.stream = {msg->actor_id, msg->actor_epoch};
    report.failed = msg->state == "failed";
    report.error = msg->error;
    report.envs = msg->envs;
    report.chunk_steps = msg->chunk_steps;
    report.env_steps = msg->env_steps;
    coordinator_->on_status(report, algorithms::LearnerCoordinator::Clock::now());
  } catch (const std::exception& e) {
    rejections_.reject("exception.actor_status", e.what());
  }
}

void LearnerNode::on_rollout(const Rollout::ConstPtr& msg) {
  const auto start = std::chrono::steady_clock::now();
  const double latency = (ros::Time::now() - msg->header.stamp).toSec();
  struct Account {  // on every path out, refused chunks included
    Ingest& in;
    std::chrono::steady_clock::time_point start;
    double latency;
    uint64_t steps;
    ~Account() {
      const double spent =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      std::lock_guard<std::mutex> lock(in.mutex);
      ++in.chunks;
      in.steps += steps;
      in.handler_seconds += spent;
      in.latency_seconds += latency;
      in.latency_max_seconds = std::max(in.latency_max_seconds, latency);
    }
  } account{ingest_, start, latency, static_cast<uint64_t>(msg->steps) * msg->envs};
  if (!auth_.check(*msg, rollouts_topic_, rejections_)) return;
  try {
    algorithms::StepChunk chunk;
    try {
      chunk = chunk_from_msg(*msg);
    } catch (const InputError& e) {
      rejections_.reject("rollout", e.what());
      return;
    }
    algorithms::RolloutHeader header;
    header.stream = {msg->actor_id, msg->actor_epoch};
    header.sequence = msg->sequence;
    header.policy_version = msg->policy_version;
    header.learner_epoch = msg->learner_epoch;
    header.observation_size = msg->observation_size;
    header.action_size = msg->action_size;
    coordinator_->on_rollout(header, std::move(chunk),
                             algorithms::LearnerCoordinator::Clock::now());
  } catch (const std::exception& e) {
    rejections_.reject("exception.rollout", e.what());
  }
}

bool LearnerNode::save_service(SaveCheckpoint::Request& req, SaveCheckpoint::Response& res) {
  return auth_.serve(req, res, save_service_name_, rejections_, [&] { save(req, res); });
}

bool LearnerNode::load_service(LoadCheckpoint::Request& req, LoadCheckpoint::Response& res) {
  return auth_.serve(req, res, load_service_name_, rejections_, [&] { load(req, res); });
}

void LearnerNode::save(const SaveCheckpoint::Request& req, SaveCheckpoint::Response& res) {
  const std::string& root = coordinator_->checkpoint_dir();
  try {
    const std::string dir =
        algorithms::allowed_checkpoint_path(req.path, root, allow_any_checkpoint_path_);
    if (dir.empty()) {
      res.ok = false;
      res.error = root.empty() && req.path.empty()
                      ? "no path given and no ~checkpoint_dir set"
                      : "path '" + req.path + "' is not under ~checkpoint_dir ('" + root +
                            "'; ~allow_any_checkpoint_path allows any)";
      rejections_.reject("save_checkpoint.path", res.error);
      return;
    }
    res.policy_version = coordinator_->save(dir);
    res.path = dir;
    res.ok = true;
  } catch (const std::exception& e) {
    res.ok = false;
    res.error = e.what();
  }
}

void LearnerNode::load(const LoadCheckpoint::Request& req, LoadCheckpoint::Response& res) {
  const std::string& root = coordinator_->checkpoint_dir();
  try {
    const std::string dir =
        algorithms::allowed_checkpoint_path(req.path, root, allow_any_checkpoint_path_);
    if (dir.empty()) {
      res.ok = false;
      res.error = "path '" + req.path + "' is not under ~checkpoint_dir ('" + root +
                  "'; ~allow_any_checkpoint_path allows any)";
      rejections_.reject("load_checkpoint.path", res.error);
      return;
    }
    coordinator_->load(dir);
    res.ok = true;
    res.policy_version = coordinator_->progress().version;
  } catch (const std::exception& e) {
    res.ok = false;
    res.error = e.what();
  }
}

void LearnerNode::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status) {
  rejections_.report(status, "some rollouts were rejected");
  auth_.report(status);
  const algorithms::CoordinatorStatus s = coordinator_->status();
  status.add("algorithm", s.algorithm);
  status.add("iteration", s.iteration);
  status.add("policy_version", s.policy_version);
  status.add("env_steps", s.env_steps);
  status.add("learner_epoch", s.learner_epoch);
  status.add("received_steps", s.received_steps);
  status.add("unassigned_steps", s.unassigned_steps);
  status.add("live_actors", s.live_actors);
  status.add("actor_deaths", s.actor_deaths);
  status.add("stalls", s.stalls);
  status.add("last_checkpoint_seconds", s.last_checkpoint_seconds);
  status.add("last_checkpoint_write_seconds", s.last_checkpoint_write_seconds);
  {
    std::lock_guard<std::mutex> lock(ingest_.mutex);
    status.add("chunks_received", ingest_.chunks);
    status.add("chunk_steps_received", ingest_.steps);
    status.add("ingest_handler_seconds", ingest_.handler_seconds);
    status.add("chunk_latency_seconds_sum", ingest_.latency_seconds);
    status.add("chunk_latency_max_seconds", ingest_.latency_max_seconds);
    ingest_.latency_max_seconds = 0;
  }
  if (s.failed) status.summary(diagnostic_msgs::DiagnosticStatus::ERROR, "an actor failed");
}

}  // namespace sa_rl::ros_bridge
