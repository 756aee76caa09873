// The off-policy family's coordinator (learner_coordinator.h): step credits, the update
// thread, reports and model selection. The replay, the rate limiter and the checkpoint's
// contents are the trainer's (OffPolicyTrainer).

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "sa_rl/algorithms/collectors.h"
#include "sa_rl/algorithms/coordinators.h"
#include "sa_rl/common/error.h"
#include "sa_rl/common/log.h"
#include "sa_rl/envs/env.h"

namespace sa_rl::algorithms {

OffPolicyCoordinator::OffPolicyCoordinator(std::unique_ptr<Trainer> trainer,
                                           CoordinatorSettings settings, LearnerHost& host)
    : LearnerCoordinator(std::move(trainer), std::move(settings), host),
      action_size_(envs::make_env(trainer_->env())->action_size()) {}

OffPolicyCoordinator::~OffPolicyCoordinator() { stop_threads(); }

void OffPolicyCoordinator::start_locked() {
  publish_policy();
  publish_credits();
  update_thread_ = std::thread([this] { update_loop(); });
}

void OffPolicyCoordinator::stop_threads() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_updates_ = true;
    data_arrived_.notify_all();
  }
  if (update_thread_.joinable()) update_thread_.join();
  if (eval_thread_.joinable()) eval_thread_.join();
}

void OffPolicyCoordinator::loaded() { report_steps_ = trainer_->progress().env_steps; }

bool OffPolicyCoordinator::admissible(const ActorReport& r) {
  if (r.envs == 0 || r.chunk_steps == 0) {
    host_.reject("actor_status.envs", "actor " + std::to_string(r.stream.actor) +
                                          " reports no env copies or chunk steps");
    return false;
  }
  return true;
}

void OffPolicyCoordinator::joined(const ActorReport& r) {
  credits_.join(r.stream, static_cast<int64_t>(r.env_steps),
                static_cast<int64_t>(r.envs) * r.chunk_steps);
  log_message(LogLevel::kInfo,
              "learner: actor " + std::to_string(r.stream.actor) + " (epoch " +
                  std::to_string(r.stream.epoch) + ", " + std::to_string(r.envs) +
                  " env copies, chunks of " + std::to_string(r.chunk_steps) + " steps) joined; " +
                  std::to_string(actors_.size()) + " live");
  redistribute_credits();
}

void OffPolicyCoordinator::heard(const ActorReport& r) {
  credits_.stepped(r.stream, static_cast<int64_t>(r.env_steps));
}

void OffPolicyCoordinator::departed(const StreamId& gone, const char* why) {
  credits_.leave(gone);  // its unused credit returns to the others
  log_message(LogLevel::kWarning, "learner: actor " + std::to_string(gone.actor) + " (epoch " +
                                      std::to_string(gone.epoch) + ") " + why +
                                      "; its credit goes to the " +
                                      std::to_string(actors_.size()) + " others");
  redistribute_credits();
}

void OffPolicyCoordinator::redistribute_credits() {
  // Actors step whole chunks: the run ends at the first chunk boundary at or past total_steps.
  const RateLimiter& limiter = trainer().limiter();
  const int64_t allowance = std::min<int64_t>(
      limiter.step_allowance(), trainer().total_steps() + credits_.largest_quantum() - 1);
  if (credits_.distribute(allowance, limiter.steps(), trainer().settings().rate_slack) ||
      credits_pending_)
    publish_credits();
}

void OffPolicyCoordinator::publish_credits() {
  const Time now = Clock::now();
  if (settings_.credits_interval > 0 &&
      std::chrono::duration<double>(now - credits_sent_).count() < settings_.credits_interval) {
    credits_pending_ = true;
    return;
  }
  host_.publish_credits(settings_.learner_epoch, credits_.credits());
  credits_sent_ = now;
  credits_pending_ = false;
}

void OffPolicyCoordinator::check_stalls(Time) {
  if (credits_pending_) publish_credits();
}

void OffPolicyCoordinator::take(const RolloutHeader& h, StepChunk chunk, Time now) {
  bool warmup_over = false;
  try {
    warmup_over = trainer().add(chunk);
  } catch (const InputError& e) {
    host_.reject("rollout.transitions", e.what());
    return;
  }
  credits_.received(h.stream, static_cast<int64_t>(chunk.steps) * chunk.envs);
  for (const envs::FinishedEpisode& e : chunk.finished) {
    report_returns_ += e.episode_return;
    ++report_episodes_;
  }
  actors_.progressed(h.stream, now);
  // The warm-up's end is news for the actors: they stop acting at random.
  if (warmup_over) {
    trainer().next_version();
    publish_policy();
  }
  redistribute_credits();
  data_arrived_.notify_all();
}

void OffPolicyCoordinator::update_loop() {
  const OffPolicySettings settings = trainer().settings();
  OffPolicyStats stats;
  long since_report = 0;
  double update_seconds = 0;
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stop_updates_ && !failed_ && !done_) {
    if (!trainer().can_update()) {
      if (trainer().finished()) {
        finish_run(lock, stats, update_seconds, since_report);
        break;
      }
      // A pending credit change goes out within credits_interval even if no chunk comes (every
      // actor may be waiting for it).
      if (credits_pending_)
        data_arrived_.wait_for(lock, std::chrono::duration<double>(settings_.credits_interval));
      else
        data_arrived_.wait_for(lock, std::chrono::milliseconds(100));
      if (credits_pending_) publish_credits();
      continue;
    }
    const ReplaySample sample = trainer().sample();
    lock.unlock();
    const Time start = Clock::now();
    stats = trainer().learn(sample);
    update_seconds += std::chrono::duration<double>(Clock::now() - start).count();
    lock.lock();
    trainer().finish(sample, stats);
    redistribute_credits();
    if (!evaluating_ && trainer().evaluation_due()) start_evaluation();
    if (++since_report < settings.publish_every) continue;
    trainer().next_version();
    publish_policy();
    report(stats, update_seconds, since_report);
    since_report = 0;
    update_seconds = 0;
    const uint64_t version = trainer_->progress().version;
    if (!settings_.checkpoint_dir.empty() &&
        version % static_cast<uint64_t>(settings_.checkpoint_every) == 0) {
      // The copy (buffer included) under the lock; the files are written in the background.
      const Time checkpoint_start = Clock::now();
      save_in_background(settings_.checkpoint_dir);
      checkpoint_seconds_ = std::chrono::duration<double>(Clock::now() - checkpoint_start).count();
      // Heartbeats waited for the lock meanwhile: not the actors' silence (a full 100k
      // SpaceInvaders replay took 3.3 s to copy beside another training, and its one actor was
      // taken as dead at every checkpoint).
      actors_.excuse_silence_since(checkpoint_start, Clock::now());
    }
  }
}

void OffPolicyCoordinator::join_evaluation(std::unique_lock<std::mutex>& lock) {
  if (!eval_thread_.joinable()) return;
  lock.unlock();
  eval_thread_.join();
  lock.lock();
}

void OffPolicyCoordinator::finish_run(std::unique_lock<std::mutex>& lock,
                                      const OffPolicyStats& stats, double update_seconds,
                                      long updates) {
  // Every step is in and every update it allows is done. A model evaluation still running
  // finishes first, so that the final checkpoint records its verdict.
  const OffPolicySettings& settings = trainer().settings();
  join_evaluation(lock);
  // A run shorter than eval_every (or whose evaluations all came before selection began) would
  // end without a model: the final policy is evaluated for it.
  if (settings.eval_every > 0 && !trainer().selection().has_best() &&
      static_cast<int64_t>(trainer_->progress().env_steps) >= settings.best_from_steps) {
    log_message(LogLevel::kInfo, "learner: no evaluation kept a model: evaluating the final policy");
    start_evaluation();
    join_evaluation(lock);
  }
  done_ = true;
  trainer().next_version();
  publish_policy();
  report(stats, update_seconds, updates);
  char line[256];
  std::snprintf(line, sizeof line, "learner: done after %lu env steps and %lld updates (%.1f s)",
                static_cast<unsigned long>(trainer_->progress().env_steps),
                static_cast<long long>(trainer().limiter().updates()), seconds_since_start());
  log_message(LogLevel::kInfo, line);
  if (!settings_.checkpoint_dir.empty()) {
    save_in_background(settings_.checkpoint_dir);
    lock.unlock();
    checkpoints_.wait();
    lock.lock();
  }
  host_.finished();
}

void OffPolicyCoordinator::start_evaluation() {
  if (eval_thread_.joinable()) eval_thread_.join();  // the last one is over (!evaluating_)
  evaluating_ = true;
  const PolicySnapshot snapshot = trainer_->snapshot();
  const uint64_t steps = trainer_->progress().env_steps;
  const OffPolicySettings settings = trainer().settings();
  eval_thread_ = std::thread([this, snapshot, steps, settings] {
    std::vector<double> returns;
    try {
      returns = evaluate_actor(trainer_->env(), snapshot.policy.network, settings.eval_episodes,
                               1000003 + steps);
    } catch (const std::exception& e) {
      log_message(LogLevel::kError, "learner: evaluation at " + std::to_string(steps) +
                                        " steps failed: " + e.what());
    }
    std::lock_guard<std::mutex> lock(mutex_);
    evaluating_ = false;
    if (returns.empty()) return;
    double mean = 0;
    for (double r : returns) mean += r;
    mean /= static_cast<double>(returns.size());
    const bool eligible = static_cast<int64_t>(steps) >= settings.best_from_steps;
    ModelSelection& selection = trainer().selection();
    const bool best = eligible && mean > selection.best_mean;
    // Selection starts where a robust run's eps reaches its target (a vanilla DQN's at 80% of
    // training, as the reference's).
    const std::string verdict =
        best ? " (best so far)"
             : (eligible ? ""
                         : " (before model selection starts at " +
                               std::to_string(settings.best_from_steps) + " steps: not kept)");
    char line[256];
    std::snprintf(line, sizeof line,
                  "learner: evaluation of version %lu at %lu env steps: mean return %.1f over %zu "
                  "episodes",
                  static_cast<unsigned long>(snapshot.version), static_cast<unsigned long>(steps),
                  mean, returns.size());
    log_message(LogLevel::kInfo, line + verdict);
    if (!best) return;
    selection.best_mean = mean;
    selection.best_version = snapshot.version;
    selection.best_steps = steps;
    if (settings_.checkpoint_dir.empty()) return;
    // The selected model: its policy (and critic) with its evaluation, in the checkpoint format.
    TrainerState model;
    model.state = {{"version", snapshot.version},
                   {"iteration", snapshot.version},
                   {"env_steps", steps},
                   {"env", trainer_->env()},
                   {"algorithm", snapshot.algorithm},
                   {"policy_kind", policy_kind_name(snapshot.kind)},
                   {"eval_mean", mean},
                   {"eval_returns", returns}};
    model.networks["policy"] = snapshot.policy;
    if (snapshot.value) model.networks["value"].network = *snapshot.value;  // DDPG's critic
    const std::string dir = settings_.checkpoint_dir + "/best";
    checkpoints_.submit(dir, [dir, model] { write_trainer_state(dir, model); });
  });
}

void OffPolicyCoordinator::report(const OffPolicyStats& stats, double update_seconds,
                                  long updates) {
  const Time now = Clock::now();
  const double window = std::chrono::duration<double>(now - report_start_).count();
  const uint64_t env_steps = trainer_->progress().env_steps;
  TrainingReport r;
  r.iteration = trainer_->progress().version;
  r.policy_version = trainer_->progress().version;
  r.env_steps = env_steps;
  r.steps_per_second = static_cast<double>(env_steps - report_steps_) / std::max(window, 1e-9);
  r.mean_return = report_episodes_ > 0 ? report_returns_ / report_episodes_ : std::nan("");
  r.episodes = report_episodes_;
  r.policy_loss = stats.actor_loss;
  r.value_loss = stats.critic_loss;
  r.update_seconds = update_seconds;
  r.sa_regularizer = stats.regularizer;
  r.sa_eps = stats.robust_eps;
  r.sa_seconds = stats.regularizer_seconds;
  r.actors = static_cast<uint32_t>(actors_.size());
  r.checkpoint_seconds = checkpoint_seconds_;
  r.checkpoint_write_seconds = checkpoints_.last_seconds();
  r.updates = static_cast<uint64_t>(trainer().limiter().updates());
  r.update_ratio = trainer().limiter().ratio();
  r.updates_per_second = static_cast<double>(updates) / std::max(window, 1e-9);
  r.replay_size = static_cast<uint64_t>(trainer().replay().size());
  r.q_mean = stats.q_mean;
  record(r);
  progress_rate_.add(window, static_cast<double>(env_steps - report_steps_));
  const double eta = progress_rate_.seconds_for(static_cast<double>(trainer().total_steps()) -
                                                static_cast<double>(env_steps));
  const std::string sa = stats.robust_eps > 0 ? ", SA regularizer " +
                                                    std::to_string(stats.regularizer) +
                                                    " at eps " + std::to_string(stats.robust_eps)
                                              : std::string();
  char line[512];
  std::snprintf(line, sizeof line,
                "learner: version %lu, %lu/%lld env steps, %lld updates (ratio %.3f, %.0f/s), "
                "%.0f steps/s, mean return %.1f (%u episodes), critic loss %.4g%s, ETA %.0f s",
                static_cast<unsigned long>(r.policy_version), static_cast<unsigned long>(env_steps),
                static_cast<long long>(trainer().total_steps()),
                static_cast<long long>(r.updates), r.update_ratio, r.updates_per_second,
                r.steps_per_second, r.mean_return, r.episodes, r.value_loss, sa.c_str(), eta);
  log_message(LogLevel::kInfo, line);
  report_returns_ = 0;
  report_episodes_ = 0;
  report_steps_ = env_steps;
  report_start_ = now;
}

}  // namespace sa_rl::algorithms
