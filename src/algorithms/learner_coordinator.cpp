// What both families of coordinators share (learner_coordinator.h): admission and liveness of
// actor processes, the chunks' checks, the start gate, checkpoints, save and load. The
// families are in on_policy_coordinator.cpp and off_policy_coordinator.cpp.

#include "sa_rl/algorithms/learner_coordinator.h"

#include <filesystem>

#include "sa_rl/algorithms/coordinators.h"
#include "sa_rl/common/error.h"
#include "sa_rl/common/log.h"

namespace sa_rl::algorithms {

void CoordinatorSettings::check() const {
  if (checkpoint_every < 1) throw InputError("~checkpoint_every: expected an integer >= 1");
  if (!(stall_timeout > 0)) throw InputError("~stall_timeout: expected a number of seconds > 0");
  if (!(actor_timeout > 0)) throw InputError("~actor_timeout: expected a number of seconds > 0");
  if (!(start_timeout > 0)) throw InputError("~start_timeout: expected a number of seconds > 0");
  if (!(credits_interval >= 0) || credits_interval > 60)
    throw InputError("~credits_interval: expected a number of seconds in [0, 60]");
}

std::unique_ptr<LearnerCoordinator> LearnerCoordinator::make(std::unique_ptr<Trainer> trainer,
                                                             CoordinatorSettings settings,
                                                             LearnerHost& host) {
  settings.check();
  if (trainer == nullptr) throw InputError("LearnerCoordinator: no trainer");
  if (trainer->family() == Family::kOnPolicy)
    return std::unique_ptr<LearnerCoordinator>(
        new OnPolicyCoordinator(std::move(trainer), std::move(settings), host));
  return std::unique_ptr<LearnerCoordinator>(
      new OffPolicyCoordinator(std::move(trainer), std::move(settings), host));
}

LearnerCoordinator::LearnerCoordinator(std::unique_ptr<Trainer> trainer,
                                       CoordinatorSettings settings, LearnerHost& host)
    : trainer_(std::move(trainer)),
      settings_(std::move(settings)),
      host_(host),
      actors_(settings_.actor_timeout, settings_.stall_timeout),
      checkpoints_([](const std::string& dir, const std::string& error) {
        log_message(LogLevel::kError, "learner: checkpoint to " + dir + " failed: " + error);
      }),
      algorithm_(trainer_->name()),
      family_(trainer_->family()) {
  observation_size_ = trainer_->snapshot().policy.input_size();
  started_ = !settings_.ready_to_start;
  training_start_ = report_start_ = Clock::now();
}

LearnerCoordinator::~LearnerCoordinator() = default;

void LearnerCoordinator::stop() {
  stop_threads();
  checkpoints_.wait();
}

TrainingProgress LearnerCoordinator::progress() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return trainer_->progress();
}

void LearnerCoordinator::start() {
  std::lock_guard<std::mutex> lock(mutex_);
  training_start_ = report_start_ = Clock::now();
  start_locked();
}

double LearnerCoordinator::seconds_since_start() const {
  return std::chrono::duration<double>(Clock::now() - training_start_).count();
}

void LearnerCoordinator::publish_policy(const std::vector<Grant>& grants) {
  host_.publish_policy(trainer_->snapshot(), settings_.learner_epoch, grants);
}

void LearnerCoordinator::fail(int code, const std::string& why) {
  failed_ = true;
  host_.failed(code, why);
}

bool LearnerCoordinator::start_gate_open() {
  if (started_) return true;
  if (!settings_.ready_to_start()) return false;
  started_ = true;
  training_start_ = report_start_ = Clock::now();  // the wait is not training time
  log_message(LogLevel::kInfo,
              "learner: " + settings_.start_condition + ": admitting actors");
  return true;
}

void LearnerCoordinator::admit(const ActorReport& report, Time now) {
  for (const StreamId& old : actors_.predecessors(report.stream))
    remove(old, "was replaced by a new process");
  actors_.admit(report.stream, static_cast<int>(report.envs), now);
  joined(report);
}

void LearnerCoordinator::remove(const StreamId& gone, const char* why) {
  actors_.remove(gone);
  ++deaths_;
  departed(gone, why);
  sequences_.forget(gone);
}

void LearnerCoordinator::on_status(const ActorReport& report, Time now) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (failed_ || over()) return;
  if (report.failed) {
    fail(3, "actor " + std::to_string(report.stream.actor) + " failed (" + report.error +
                "); training stops at iteration " + std::to_string(trainer_->progress().iteration));
    return;
  }
  if (!start_gate_open()) return;  // its next status (2 Hz) is heard again
  if (actors_.known(report.stream)) {
    actors_.heard(report.stream, now);
    heard(report);
    return;
  }
  if (admissible(report)) admit(report, now);
}

void LearnerCoordinator::check_actors(Time now) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (failed_ || over()) return;
  if (!start_gate_open()) {
    const double waited = std::chrono::duration<double>(now - training_start_).count();
    if (waited > settings_.start_timeout) {
      char timeout[32];
      std::snprintf(timeout, sizeof timeout, "%g", settings_.start_timeout);
      fail(3, std::string("not ready to start after ") + timeout + " s (~start_timeout): " +
                  settings_.start_condition + " did not happen; training does not start");
    }
    return;
  }
  for (const auto& [stream, silent] : actors_.dead(now)) {
    char seconds[32];
    std::snprintf(seconds, sizeof seconds, "%.1f", silent);
    log_message(LogLevel::kWarning, "learner: actor " + std::to_string(stream.actor) +
                                        " (epoch " + std::to_string(stream.epoch) +
                                        ") silent for " + seconds + " s: taken as dead");
    remove(stream, "died");
  }
  check_stalls(now);
}

void LearnerCoordinator::on_rollout(const RolloutHeader& h, StepChunk chunk, Time now) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (failed_ || over()) return;  // training is over
  // ATLA's adversary acts with one perturbation entry per observation entry.
  if (static_cast<int>(h.observation_size) != observation_size_ ||
      static_cast<int>(h.action_size) != rollout_action_size()) {
    host_.reject("rollout", "observation/action sizes " + std::to_string(h.observation_size) +
                                "/" + std::to_string(h.action_size) + " do not match " +
                                trainer_->env() + " (" + std::to_string(observation_size_) + "/" +
                                std::to_string(rollout_action_size()) + ")");
    return;
  }
  if (h.learner_epoch != settings_.learner_epoch) {
    host_.reject("stale_epoch", "a rollout for learner epoch " + std::to_string(h.learner_epoch) +
                                    ", this one is " + std::to_string(settings_.learner_epoch));
    return;
  }
  if (!sequences_.accept(h.stream, h.sequence)) {
    host_.reject("duplicate_rollout", "actor " + std::to_string(h.stream.actor) + " chunk " +
                                          std::to_string(h.sequence) + " again (or out of order)");
    return;
  }
  take(h, std::move(chunk), now);
}

void LearnerCoordinator::record(const TrainingReport& report) {
  curve_.add(report, seconds_since_start());
  host_.publish_report(report);
}

void LearnerCoordinator::save_in_background(const std::string& dir) {
  // The copy here, under the caller's lock; the files in the background. The previous write must
  // be done first (it is, unless the disk is slower than an iteration; the wait then shows in
  // checkpoint_seconds): a resume loses at most one version.
  auto state = std::make_shared<TrainerState>(trainer_->checkpoint());
  if (!curve_.csv().empty()) state->files["train_stats.csv"] = curve_.csv();
  checkpoints_.submit(dir, [dir, state] { write_trainer_state(dir, *state); });
}

uint64_t LearnerCoordinator::save(const std::string& dir) {
  std::lock_guard<std::mutex> lock(mutex_);
  checkpoints_.wait();
  TrainerState state = trainer_->checkpoint();
  if (!curve_.csv().empty()) state.files["train_stats.csv"] = curve_.csv();
  write_trainer_state(dir, state);
  return trainer_->progress().version;
}

void LearnerCoordinator::load(const std::string& dir) {
  std::lock_guard<std::mutex> lock(mutex_);
  TrainerState layout = trainer_->layout();
  layout.files["train_stats.csv"];
  const TrainerState state = read_trainer_state(dir, layout);
  trainer_->restore(state);
  const auto curve = state.files.find("train_stats.csv");
  curve_.restore(curve != state.files.end() ? curve->second : std::string(),
                 trainer_->progress().version);
  loaded();
}

CoordinatorStatus LearnerCoordinator::status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  CoordinatorStatus s;
  s.algorithm = algorithm_;
  s.iteration = trainer_->progress().iteration;
  s.policy_version = trainer_->progress().version;
  s.env_steps = trainer_->progress().env_steps;
  s.learner_epoch = settings_.learner_epoch;
  s.live_actors = actors_.size();
  s.actor_deaths = deaths_;
  s.stalls = stalls_;
  s.last_checkpoint_seconds = checkpoint_seconds_;
  s.last_checkpoint_write_seconds = checkpoints_.last_seconds();
  s.failed = failed_;
  s.done = over();
  fill_status(s);
  return s;
}

std::string allowed_checkpoint_path(const std::string& requested,
                                    const std::string& checkpoint_dir, bool allow_any) {
  namespace fs = std::filesystem;
  const std::string path = requested.empty() ? checkpoint_dir : requested;
  if (path.empty()) return "";
  if (allow_any) return path;
  if (checkpoint_dir.empty()) return "";
  // Under checkpoint_dir (itself included), after resolving "..", symlinks and relative parts.
  std::error_code ec;
  const fs::path root = fs::weakly_canonical(fs::absolute(checkpoint_dir), ec);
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

}  // namespace sa_rl::algorithms
