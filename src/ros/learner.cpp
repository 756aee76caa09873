#include "sa_rl/ros/learner.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <utility>

#include "sa_rl/PolicyParams.h"
#include "sa_rl/TrainStats.h"
#include "sa_rl/common/atomic_file.h"
#include "sa_rl/common/config.h"
#include "sa_rl/attacks/attack.h"
#include "sa_rl/common/error.h"
#include "sa_rl/envs/env.h"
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
    : nh_(nh),
      pnh_(pnh),
      diagnostics_(nh, pnh),
      checkpoints_([](const std::string& dir, const std::string& error) {
        ROS_ERROR("learner: checkpoint to %s failed: %s", dir.c_str(), error.c_str());
      }) {
  route_core_log_to_rosconsole();
  std::string config_path;
  int seed = 0;
  bool resume = false;
  pnh_.param<std::string>("env", env_name_, "InvertedPendulum-v2");
  pnh_.param<std::string>("config", config_path, "");
  int iterations = 100;
  pnh_.param("iterations", iterations, 100);
  pnh_.param("seed", seed, 0);
  pnh_.param<std::string>("checkpoint_dir", checkpoint_dir_, "");
  pnh_.param("checkpoint_every", checkpoint_every_, 1);
  pnh_.param("resume", resume, false);
  pnh_.param("stall_timeout", stall_timeout_, 5.0);
  pnh_.param("actor_timeout", actor_timeout_, 2.0);
  pnh_.param("start_after_subscribers", start_after_subscribers_, 0);
  pnh_.param("start_timeout", start_timeout_, 60.0);
  pnh_.param("allow_any_checkpoint_path", allow_any_checkpoint_path_, false);
  pnh_.param("exit_when_done", exit_when_done_, false);
  int steps_override = 0;
  pnh_.param("steps_per_iteration", steps_override, 0);
  std::string algorithm;
  pnh_.param<std::string>("algorithm", algorithm, "ppo");
  int total_steps = 0;
  pnh_.param("total_steps", total_steps, 0);
  // Recorded in the checkpoint: the actors' attack during training (the adversarially trained
  // baselines), so that results never count such a run as a vanilla one.
  std::string training_attack;
  double training_attack_eps = 0, training_attack_ratio = 1;
  pnh_.param<std::string>("training_attack", training_attack, "none");
  pnh_.param("training_attack_eps", training_attack_eps, 0.0);
  pnh_.param("training_attack_ratio", training_attack_ratio, 1.0);
  algorithms::TrainerSetup setup;
  pnh_.param<std::string>("victim", setup.victim.victim, "");
  pnh_.param("victim_eps", setup.victim.eps, 0.0);
  pnh_.param("victim_deterministic", setup.victim.deterministic_victim, true);
  std::string victim_kind;
  pnh_.param<std::string>("victim_kind", victim_kind, "sa_rl");
  try {
    attacks::check_attack_name(training_attack, "~training_attack");
    setup.victim.kind = algorithms::parse_adversary_kind(victim_kind, "~victim_kind");
  } catch (const InputError& e) {
    fatal(e.what());
  }
  if (training_attack != "none")
    setup.training_attack = {{"attack", training_attack},
                             {"eps", training_attack_eps},
                             {"ratio", training_attack_ratio}};
  learner_epoch_ = draw_process_epoch();
  if (seed < 0) fatal("~seed: expected an integer >= 0");
  if (checkpoint_every_ < 1) fatal("~checkpoint_every: expected an integer >= 1");
  if (resume && checkpoint_dir_.empty()) fatal("~resume: needs ~checkpoint_dir");
  if (!(stall_timeout_ > 0)) fatal("~stall_timeout: expected a number of seconds > 0");
  if (!(actor_timeout_ > 0)) fatal("~actor_timeout: expected a number of seconds > 0");
  if (start_after_subscribers_ < 0)
    fatal("~start_after_subscribers: expected an integer >= 0 (0: admit actors at once)");
  if (!(start_timeout_ > 0)) fatal("~start_timeout: expected a number of seconds > 0");
  actors_ = algorithms::ActorRegistry(actor_timeout_, stall_timeout_);
  started_ = start_after_subscribers_ == 0;
  setup.env = env_name_;
  setup.seed = static_cast<uint64_t>(seed);
  setup.iterations = iterations;
  setup.steps_per_iteration = steps_override;
  setup.total_steps = total_steps;
  // The trainer (and the resumed state) before anything is served.
  try {
    const algorithms::AlgorithmInfo& info = algorithms::find_algorithm(algorithm, "~algorithm");
    if (!config_path.empty()) setup.config = load_algorithm_config(config_path, info);
    trainer_ = info.make(setup);
    on_ = dynamic_cast<algorithms::OnPolicyTrainer*>(trainer_.get());
    off_ = dynamic_cast<algorithms::OffPolicyTrainer*>(trainer_.get());
    observation_size_ = trainer_->snapshot().policy.network.input_size();
    action_size_ = off_ != nullptr ? envs::make_env(env_name_)->action_size()
                                   : on_->rollout_action_size();
  } catch (const InputError& e) {
    fatal(e.what());
  }
  if (!setup.victim.victim.empty()) {
    ROS_INFO(
        "learner: training the adversary (~victim_kind = %s) of ~victim = %s at ~victim_eps = %g "
        "(victim %s)",
        algorithms::adversary_kind_name(setup.victim.kind), setup.victim.victim.c_str(),
        setup.victim.eps, setup.victim.deterministic_victim ? "deterministic" : "stochastic");
  }
  ROS_INFO(
      "learner: ~algorithm = %s (%s), ~env = %s, ~config = %s, ~iterations = %d, ~seed = %d, "
      "~checkpoint_dir = '%s', ~checkpoint_every = %d, ~resume = %s, ~stall_timeout = %g s, "
      "~actor_timeout = %g s, ~allow_any_checkpoint_path = %s",
      algorithm.c_str(), algorithms::family_name(trainer_->family()), env_name_.c_str(),
      setup.config_name().c_str(), iterations, seed, checkpoint_dir_.c_str(), checkpoint_every_,
      resume ? "true" : "false", stall_timeout_, actor_timeout_,
      allow_any_checkpoint_path_ ? "true" : "false");
  ROS_INFO("learner: %s", trainer_->describe().c_str());
  if (on_ != nullptr) iteration_steps_ = algorithms::OnPolicyIteration(on_->steps_per_iteration());
  if (resume) {
    try {
      load(checkpoint_dir_);
      ROS_INFO("learner: resumed from %s at version %lu, %lu env steps", checkpoint_dir_.c_str(),
               static_cast<unsigned long>(progress().version),
               static_cast<unsigned long>(progress().env_steps));
    } catch (const InputError& e) {
      fatal(std::string("~resume: ") + e.what());
    }
  }
  const bool off = off_ != nullptr;
  policy_pub_ = nh_.advertise<PolicyParams>("policy", 1, true);
  stats_pub_ = nh_.advertise<TrainStats>("train_stats", 100, true);
  if (off) credits_pub_ = nh_.advertise<StepCredits>("step_credits", 10, true);
  rollout_sub_ = nh_.subscribe("rollouts", 1000, &LearnerNode::on_rollout, this,
                               ros::TransportHints().tcpNoDelay());
  status_sub_ = nh_.subscribe("actor_status", 100, &LearnerNode::on_status, this);
  save_srv_ = nh_.advertiseService("save_checkpoint", &LearnerNode::save_service, this);
  load_srv_ = nh_.advertiseService("load_checkpoint", &LearnerNode::load_service, this);
  diagnostics_.setHardwareID("sa_rl");
  diagnostics_.add("learner", this, &LearnerNode::diagnose);
  diagnostics_timer_ = nh_.createTimer(ros::Duration(1.0),
                                       [this](const ros::TimerEvent&) { diagnostics_.update(); });
  training_start_ = iteration_start_ = Clock::now();
  actors_timer_ = nh_.createWallTimer(ros::WallDuration(0.25),
                                      [this](const ros::WallTimerEvent&) { check_actors(); });
  if (off) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      publish_policy();
      publish_credits();
    }
    update_thread_ = std::thread([this] { off_policy_loop(); });
  } else {
    std::lock_guard<std::mutex> lock(mutex_);
    begin_iteration();
  }
  ROS_INFO("learner: epoch %lu, published policy version %lu; waiting for actors on %s",
           static_cast<unsigned long>(learner_epoch_),
           static_cast<unsigned long>(progress().version),
           status_sub_.getTopic().c_str());
  ROS_INFO("learner: ~start_after_subscribers = %d, ~start_timeout = %g s%s",
           start_after_subscribers_, start_timeout_,
           started_ ? "" : ": actors are admitted once train_stats has that many subscribers");
}

bool LearnerNode::start_gate_open() {
  if (started_) return true;
  const uint32_t subscribers = stats_pub_.getNumSubscribers();
  if (subscribers < static_cast<uint32_t>(start_after_subscribers_)) return false;
  started_ = true;
  training_start_ = iteration_start_ = Clock::now();  // the wait is not training time
  ROS_INFO("learner: %u subscribers on %s: admitting actors", subscribers,
           stats_pub_.getTopic().c_str());
  return true;
}

void LearnerNode::publish_policy() {
  PolicyParams msg = to_msg(trainer_->snapshot());
  msg.header.stamp = ros::Time::now();
  msg.learner_epoch = learner_epoch_;
  set_grants(msg, iteration_steps_.grants());
  policy_pub_.publish(msg);
}

void LearnerNode::begin_iteration() {
  iteration_steps_.begin(actors_.live());
  regrants_this_iteration_ = 0;
  actors_.all_progressed(Clock::now());
  publish_policy();
}

void LearnerNode::end_stream(const algorithms::StreamId& stream, const std::string& why,
                             const algorithms::LiveActors& takers) {
  // Its steps so far stay; what it still owed goes to `takers`.
  const long owed = iteration_steps_.granted(stream) - iteration_steps_.received(stream);
  const bool regranted = iteration_steps_.revoke(stream, takers);
  if (owed <= 0) return;
  ++regrants_this_iteration_;
  ROS_WARN(
      "learner: actor %u (epoch %lu) %s owing %ld of iteration %lu's steps; %s (%ld steps kept "
      "from it)",
      stream.actor, static_cast<unsigned long>(stream.epoch), why.c_str(), owed,
      static_cast<unsigned long>(progress().iteration + 1),
      regranted ? "granted again" : "waiting for an actor to grant them to",
      iteration_steps_.received(stream));
  actors_.all_progressed(Clock::now());
  publish_policy();
}

void LearnerNode::admit_actor(const algorithms::StreamId& stream, int envs, Clock::time_point now) {
  for (const algorithms::StreamId& old : actors_.predecessors(stream))
    remove_actor(old, "was replaced by a new process");
  actors_.admit(stream, envs, now);
}

void LearnerNode::remove_actor(const algorithms::StreamId& gone, const char* why) {
  actors_.remove(gone);
  ++deaths_;
  if (off_ != nullptr) {
    credits_.leave(gone);  // its unused credit returns to the others
    sequences_.forget(gone);
    ROS_WARN("learner: actor %u (epoch %lu) %s; its credit goes to the %zu others", gone.actor,
             static_cast<unsigned long>(gone.epoch), why, actors_.size());
    redistribute_credits();
    return;
  }
  end_stream(gone, why, actors_.live());
  sequences_.forget(gone);
}

void LearnerNode::on_status(const ActorStatus::ConstPtr& msg) {
  try {
    std::lock_guard<std::mutex> lock(mutex_);
    if (failed_ || done_ || finished_on_policy()) return;
    const algorithms::StreamId stream{msg->actor_id, msg->actor_epoch};
    if (msg->state == "failed") {
      failed_ = true;
      ROS_FATAL("learner: actor %u failed (%s); training stops at iteration %lu", msg->actor_id,
                msg->error.c_str(), static_cast<unsigned long>(progress().iteration));
      request_exit(3);
      return;
    }
    if (!start_gate_open()) return;  // its next status (2 Hz) is heard again
    if (off_ != nullptr) {
      off_policy_join(stream, *msg);
      return;
    }
    const long steps = on_->steps_per_iteration();
    if (msg->envs == 0 || steps % static_cast<long>(msg->envs) != 0) {
      rejections_.reject("actor_status.envs",
                         "actor " + std::to_string(msg->actor_id) + " has " +
                             std::to_string(msg->envs) + " env copies, which do not divide " +
                             std::to_string(steps) + " steps");
      return;
    }
    const Clock::time_point now = Clock::now();
    if (actors_.known(stream)) {
      actors_.heard(stream, now);
      return;
    }
    admit_actor(stream, static_cast<int>(msg->envs), now);
    ROS_INFO("learner: actor %u (epoch %lu, %u env copies) joined; %zu live", stream.actor,
             static_cast<unsigned long>(stream.epoch), msg->envs, actors_.size());
    // It shares what is still to come of this version (whatever waited for an actor included).
    if (iteration_steps_.rebalance(actors_.live())) {
      ++regrants_this_iteration_;
      publish_policy();
    }
  } catch (const std::exception& e) {
    rejections_.reject("exception.actor_status", e.what());
  }
}

void LearnerNode::check_actors() {
  try {
    std::lock_guard<std::mutex> lock(mutex_);
    if (failed_ || done_ || finished_on_policy()) return;
    const Clock::time_point now = Clock::now();
    const double waited = std::chrono::duration<double>(now - training_start_).count();
    if (!start_gate_open() && waited > start_timeout_) {
      failed_ = true;
      ROS_FATAL(
          "learner: ~start_after_subscribers = %d: %u subscribers on %s after %g s "
          "(~start_timeout); training does not start",
          start_after_subscribers_, stats_pub_.getNumSubscribers(), stats_pub_.getTopic().c_str(),
          start_timeout_);
      request_exit(3);
      return;
    }
    for (const auto& [stream, silent] : actors_.dead(now)) {
      ROS_WARN("learner: actor %u (epoch %lu) silent for %.1f s: taken as dead", stream.actor,
               static_cast<unsigned long>(stream.epoch), silent);
      remove_actor(stream, "died");
    }
    if (off_ != nullptr) return;  // no grants to stall on
    // Alive but not delivering (a lost chunk, a hung adversary): its share goes to the others.
    // One per check: ending a stream restarts every actor's progress clock.
    const auto stalled = actors_.stalled(iteration_steps_.streams_owing(), now);
    if (!stalled.empty()) {
      const auto& [stream, idle] = stalled.front();
      ++stalls_;
      // Alone, it gets its remainder again (a lost chunk); otherwise the others take it.
      end_stream(stream, "delivered nothing for " + std::to_string(idle) + " s",
                 actors_.size() == 1 ? actors_.live() : actors_.live(&stream));
    }
  } catch (const std::exception& e) {
    rejections_.reject("exception.check_actors", e.what());
  }
}

void LearnerNode::on_rollout(const Rollout::ConstPtr& msg) {
  try {
    take_rollout(*msg);
  } catch (const std::exception& e) {
    rejections_.reject("exception.rollout", e.what());
  }
}

void LearnerNode::take_rollout(const Rollout& msg) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (failed_ || done_ || finished_on_policy()) return;  // training is over
  algorithms::StepChunk chunk;
  try {
    chunk = chunk_from_msg(msg);
  } catch (const InputError& e) {
    rejections_.reject("rollout", e.what());
    return;
  }
  // ATLA's adversary acts with one perturbation entry per observation entry.
  const int actions = on_ != nullptr ? on_->rollout_action_size() : action_size_;
  if (static_cast<int>(msg.observation_size) != observation_size_ ||
      static_cast<int>(msg.action_size) != actions) {
    rejections_.reject("rollout",
                       "observation/action sizes " + std::to_string(msg.observation_size) + "/" +
                           std::to_string(msg.action_size) + " do not match " + env_name_);
    return;
  }
  if (msg.learner_epoch != learner_epoch_) {
    rejections_.reject("stale_epoch", "a rollout for learner epoch " +
                                          std::to_string(msg.learner_epoch) + ", this one is " +
                                          std::to_string(learner_epoch_));
    return;
  }
  const algorithms::StreamId stream{msg.actor_id, msg.actor_epoch};
  if (!sequences_.accept(stream, msg.sequence)) {
    rejections_.reject("duplicate_rollout", "actor " + std::to_string(msg.actor_id) + " chunk " +
                                                std::to_string(msg.sequence) +
                                                " again (or out of order)");
    return;
  }
  if (off_ != nullptr) {
    take_off_policy_rollout(stream, std::move(chunk));
    return;
  }
  const uint64_t version = progress().version;
  if (msg.policy_version != version) {
    rejections_.reject("stale_rollout", "policy version " + std::to_string(msg.policy_version) +
                                            ", current " + std::to_string(version));
    return;
  }
  switch (iteration_steps_.add(stream, msg.sequence, std::move(chunk))) {
    case algorithms::OnPolicyIteration::Verdict::kNoGrant:
      rejections_.reject("ungranted_rollout", "actor " + std::to_string(msg.actor_id) +
                                                  " has no grant in version " +
                                                  std::to_string(version));
      return;
    case algorithms::OnPolicyIteration::Verdict::kOverGrant:
      rejections_.reject("over_grant_rollout",
                         "actor " + std::to_string(msg.actor_id) + " sent more steps than granted");
      return;
    case algorithms::OnPolicyIteration::Verdict::kAccepted:
      break;
  }
  actors_.progressed(stream, Clock::now());
  if (iteration_steps_.complete()) {
    // Heartbeats wait in the queue while this thread updates and checkpoints: the time it was
    // deaf does not count as the actors' silence (a convex Humanoid update outlasts
    // ~actor_timeout, and every actor was taken as dead after each iteration).
    const Clock::time_point deaf_from = Clock::now();
    run_iteration();
    actors_.excuse_silence_since(deaf_from, Clock::now());
  }
}

void LearnerNode::run_iteration() {
  const auto update_start = std::chrono::steady_clock::now();
  const algorithms::IterationResult result = on_->train(iteration_steps_.take_segments());
  const auto now = std::chrono::steady_clock::now();
  const double seconds = std::chrono::duration<double>(now - iteration_start_).count();
  TrainStats s = to_msg(result.report);
  s.header.stamp = ros::Time::now();
  s.steps_per_second = static_cast<double>(result.steps) / std::max(seconds, 1e-9);
  s.update_seconds = std::chrono::duration<double>(now - update_start).count();
  s.regrants = static_cast<uint32_t>(regrants_this_iteration_);
  s.checkpoint_seconds = checkpoint_seconds_;
  s.checkpoint_write_seconds = checkpoints_.last_seconds();
  stats_pub_.publish(s);
  record_train_stats(s);
  progress_rate_.add(seconds, 1);
  const uint64_t iteration = progress().iteration;
  const auto iterations = static_cast<uint64_t>(on_->iterations());
  const double eta = progress_rate_.seconds_for(static_cast<double>(iterations - iteration));
  const std::string sa = s.sa_eps > 0 || s.sa_regularizer != 0
                             ? ", SA regularizer " + std::to_string(s.sa_regularizer) +
                                   " at eps " + std::to_string(s.sa_eps)
                             : std::string();
  ROS_INFO(
      "learner: iteration %lu/%lu%s, %lu env steps, %.0f steps/s, mean return %.1f (%u "
      "episodes)%s, ETA %.0f s",
      static_cast<unsigned long>(iteration), static_cast<unsigned long>(iterations),
      result.note.c_str(), static_cast<unsigned long>(s.env_steps), s.steps_per_second,
      s.mean_return, s.episodes, sa.c_str(), eta);
  if (!checkpoint_dir_.empty() && (iteration % checkpoint_every_ == 0 || on_->done())) {
    // On the training thread only the copy; the files are written in the background (the last
    // iteration's before the node reports done, so a finished run's checkpoint is complete).
    const auto checkpoint_start = Clock::now();
    save_in_background(checkpoint_dir_);
    checkpoint_seconds_ = std::chrono::duration<double>(Clock::now() - checkpoint_start).count();
    if (on_->done()) checkpoints_.wait();
  }
  if (!on_->done()) {
    begin_iteration();
  } else {
    ROS_INFO("learner: done after %lu iterations (%.1f s)", static_cast<unsigned long>(iterations),
             std::chrono::duration<double>(Clock::now() - training_start_).count());
    iteration_steps_.begin({});
    publish_policy();
    if (exit_when_done_) {
      // A moment for the certifier and a recorder to take the final version, then end the run.
      exit_timer_ = nh_.createTimer(
          ros::Duration(2.0), [](const ros::TimerEvent&) { ros::requestShutdown(); }, true);
    }
  }
  iteration_start_ = Clock::now();
}

void LearnerNode::record_train_stats(const TrainStats& stats) {
  curve_.add(report_from_msg(stats),
             std::chrono::duration<double>(Clock::now() - training_start_).count());
}

LearnerNode::CheckpointJob LearnerNode::checkpoint_job() const {
  // Copied here (under the caller's lock); the files are written by the job.
  auto state = std::make_shared<algorithms::TrainerState>(trainer_->checkpoint());
  if (!curve_.csv().empty()) state->files["train_stats.csv"] = curve_.csv();
  return [state](const std::string& dir) { algorithms::write_trainer_state(dir, *state); };
}

std::string LearnerNode::save(const std::string& dir) {
  checkpoints_.wait();
  checkpoint_job()(dir);
  return dir;
}

void LearnerNode::save_in_background(const std::string& dir) {
  // The previous iteration's write must be done first (it is, unless the disk is slower than an
  // iteration; the wait then shows in checkpoint_seconds): a resume loses at most one iteration.
  checkpoints_.submit(dir, [dir, job = checkpoint_job()] { job(dir); });
}

LearnerNode::~LearnerNode() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_updates_ = true;
    data_arrived_.notify_all();
  }
  if (update_thread_.joinable()) update_thread_.join();
  if (eval_thread_.joinable()) eval_thread_.join();
  // checkpoints_ finishes its pending write as it is destroyed.
}

void LearnerNode::load(const std::string& dir) {
  // Everything is read and checked before anything is changed: a bad checkpoint loses nothing.
  algorithms::TrainerState layout = trainer_->layout();
  layout.files["train_stats.csv"];
  const algorithms::TrainerState state = algorithms::read_trainer_state(dir, layout);
  trainer_->restore(state);
  const auto curve = state.files.find("train_stats.csv");
  curve_.restore(curve != state.files.end() ? curve->second : std::string(), progress().version);
  report_steps_ = progress().env_steps;
}

std::string LearnerNode::checkpoint_path(const std::string& requested) const {
  namespace fs = std::filesystem;
  const std::string path = requested.empty() ? checkpoint_dir_ : requested;
  if (path.empty()) return "";
  if (allow_any_checkpoint_path_) return path;
  if (checkpoint_dir_.empty()) return "";
  // Under ~checkpoint_dir (itself included), after resolving "..", symlinks and relative parts.
  std::error_code ec;
  const fs::path root = fs::weakly_canonical(fs::absolute(checkpoint_dir_), ec);
  if (ec) return "";
  const fs::path target = fs::weakly_canonical(fs::absolute(path), ec);
  if (ec) return "";
  auto r = root.begin();
  auto t = target.begin();
  for (; r != root.end(); ++r, ++t) {
    if (t == target.end() || *r != *t) return "";
  }
  return target.string();
}

bool LearnerNode::save_service(SaveCheckpoint::Request& req, SaveCheckpoint::Response& res) {
  try {
    std::lock_guard<std::mutex> lock(mutex_);
    const std::string dir = checkpoint_path(req.path);
    if (dir.empty()) {
      res.ok = false;
      res.error = checkpoint_dir_.empty() && req.path.empty()
                      ? "no path given and no ~checkpoint_dir set"
                      : "path '" + req.path + "' is not under ~checkpoint_dir ('" +
                            checkpoint_dir_ + "'; ~allow_any_checkpoint_path allows any)";
      rejections_.reject("save_checkpoint.path", res.error);
      return true;
    }
    res.path = save(dir);
    res.ok = true;
    res.policy_version = progress().version;
  } catch (const std::exception& e) {
    res.ok = false;
    res.error = e.what();
  }
  return true;
}

bool LearnerNode::load_service(LoadCheckpoint::Request& req, LoadCheckpoint::Response& res) {
  try {
    std::lock_guard<std::mutex> lock(mutex_);
    const std::string dir = checkpoint_path(req.path);
    if (dir.empty()) {
      res.ok = false;
      res.error = "path '" + req.path + "' is not under ~checkpoint_dir ('" + checkpoint_dir_ +
                  "'; ~allow_any_checkpoint_path allows any)";
      rejections_.reject("load_checkpoint.path", res.error);
      return true;
    }
    load(dir);
    res.ok = true;
    res.policy_version = progress().version;
    if (on_ != nullptr) begin_iteration();
  } catch (const std::exception& e) {
    res.ok = false;
    res.error = e.what();
  }
  return true;
}

void LearnerNode::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status) {
  rejections_.report(status, "some rollouts were rejected");
  std::lock_guard<std::mutex> lock(mutex_);
  status.add("algorithm", trainer_->name());
  status.add("iteration", progress().iteration);
  status.add("policy_version", progress().version);
  status.add("env_steps", progress().env_steps);
  status.add("learner_epoch", learner_epoch_);
  status.add("received_steps", iteration_steps_.received());
  status.add("unassigned_steps", iteration_steps_.unassigned());
  status.add("live_actors", actors_.size());
  status.add("actor_deaths", deaths_);
  status.add("stalls", stalls_);
  status.add("last_checkpoint_seconds", checkpoint_seconds_);
  status.add("last_checkpoint_write_seconds", checkpoints_.last_seconds());
  if (failed_) status.summary(diagnostic_msgs::DiagnosticStatus::ERROR, "an actor failed");
}

}  // namespace sa_rl::ros_bridge
