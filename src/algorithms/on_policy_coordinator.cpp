// The on-policy family's coordinator (learner_coordinator.h): grants, stalls, iterations.

#include <algorithm>
#include <cstdio>

#include "sa_rl/algorithms/coordinators.h"
#include "sa_rl/common/log.h"

namespace sa_rl::algorithms {
namespace {

std::string actor_name(const StreamId& s) {
  return "actor " + std::to_string(s.actor) + " (epoch " + std::to_string(s.epoch) + ")";
}

}  // namespace

OnPolicyCoordinator::OnPolicyCoordinator(std::unique_ptr<Trainer> trainer,
                                         CoordinatorSettings settings, LearnerHost& host)
    : LearnerCoordinator(std::move(trainer), std::move(settings), host),
      iteration_(static_cast<OnPolicyTrainer&>(*trainer_).steps_per_iteration()) {}

void OnPolicyCoordinator::start_locked() {
  running_ = true;
  if (over()) {  // resumed from a finished run: nothing to grant
    iteration_.begin({});
    publish_policy();
    host_.finished();
    return;
  }
  begin_iteration();
}

void OnPolicyCoordinator::loaded() {
  if (running_ && !over()) begin_iteration();  // the loaded version's steps from now on
}

void OnPolicyCoordinator::begin_iteration() {
  iteration_.begin(actors_.live());
  regrants_ = 0;
  actors_.all_progressed(Clock::now());
  publish_policy(iteration_.grants());
}

bool OnPolicyCoordinator::admissible(const ActorReport& r) {
  const long steps = trainer().steps_per_iteration();
  if (r.envs == 0 || steps % static_cast<long>(r.envs) != 0) {
    host_.reject("actor_status.envs", "actor " + std::to_string(r.stream.actor) + " has " +
                                          std::to_string(r.envs) +
                                          " env copies, which do not divide " +
                                          std::to_string(steps) + " steps");
    return false;
  }
  return true;
}

void OnPolicyCoordinator::joined(const ActorReport& r) {
  log_message(LogLevel::kInfo, "learner: actor " + std::to_string(r.stream.actor) + " (epoch " +
                                   std::to_string(r.stream.epoch) + ", " +
                                   std::to_string(r.envs) + " env copies) joined; " +
                                   std::to_string(actors_.size()) + " live");
  // It shares what is still to come of this version (whatever waited for an actor included).
  if (running_ && iteration_.rebalance(actors_.live())) {
    ++regrants_;
    publish_policy(iteration_.grants());
  }
}

void OnPolicyCoordinator::departed(const StreamId& gone, const char* why) {
  end_stream(gone, why, actors_.live());
}

void OnPolicyCoordinator::end_stream(const StreamId& stream, const std::string& why,
                                     const LiveActors& takers) {
  // Its steps so far stay; what it still owed goes to `takers`.
  const long owed = iteration_.granted(stream) - iteration_.received(stream);
  const bool regranted = iteration_.revoke(stream, takers);
  if (owed <= 0) return;
  ++regrants_;
  log_message(LogLevel::kWarning,
              "learner: " + actor_name(stream) + " " + why + " owing " + std::to_string(owed) +
                  " of iteration " + std::to_string(trainer_->progress().iteration + 1) +
                  "'s steps; " +
                  (regranted ? "granted again" : "waiting for an actor to grant them to") + " (" +
                  std::to_string(iteration_.received(stream)) + " steps kept from it)");
  actors_.all_progressed(Clock::now());
  publish_policy(iteration_.grants());
}

void OnPolicyCoordinator::check_stalls(Time now) {
  // Alive but not delivering (a lost chunk, a hung adversary): its share goes to the others.
  // One per check: ending a stream restarts every actor's progress clock.
  const auto stalled = actors_.stalled(iteration_.streams_owing(), now);
  if (stalled.empty()) return;
  const auto& [stream, idle] = stalled.front();
  ++stalls_;
  char seconds[32];
  std::snprintf(seconds, sizeof seconds, "%g", idle);
  // Alone, it gets its remainder again (a lost chunk); otherwise the others take it.
  end_stream(stream, std::string("delivered nothing for ") + seconds + " s",
             actors_.size() == 1 ? actors_.live() : actors_.live(&stream));
}

void OnPolicyCoordinator::take(const RolloutHeader& h, StepChunk chunk, Time now) {
  const uint64_t version = trainer_->progress().version;
  if (h.policy_version != version) {
    host_.reject("stale_rollout", "policy version " + std::to_string(h.policy_version) +
                                      ", current " + std::to_string(version));
    return;
  }
  long refused = 0;
  switch (iteration_.add(h.stream, h.sequence, std::move(chunk), &refused)) {
    case OnPolicyIteration::Verdict::kTruncated:
      // Counted by kind as the refusals are: the steps beyond a grant that shrank meanwhile.
      host_.reject("over_grant_steps", "actor " + std::to_string(h.stream.actor) + ": " +
                                           std::to_string(refused) +
                                           " steps beyond its grant, which shrank; the rest taken");
      break;
    case OnPolicyIteration::Verdict::kNoGrant:
      host_.reject("ungranted_rollout", "actor " + std::to_string(h.stream.actor) +
                                            " has no grant in version " + std::to_string(version));
      return;
    case OnPolicyIteration::Verdict::kOverGrant:
      host_.reject("over_grant_rollout",
                   "actor " + std::to_string(h.stream.actor) + " sent more steps than granted");
      return;
    case OnPolicyIteration::Verdict::kAccepted:
      break;
  }
  actors_.progressed(h.stream, now);
  if (!iteration_.complete()) return;
  // Heartbeats wait in the host's queue while this thread updates and checkpoints: the time it
  // was deaf does not count as the actors' silence (a convex Humanoid update outlasts
  // actor_timeout, and every actor was taken as dead after each iteration).
  const Time deaf_from = Clock::now();
  run_iteration();
  actors_.excuse_silence_since(deaf_from, Clock::now());
}

void OnPolicyCoordinator::run_iteration() {
  const Time update_start = Clock::now();
  const IterationResult result = trainer().train(iteration_.take_segments());
  const Time now = Clock::now();
  const double seconds = std::chrono::duration<double>(now - report_start_).count();
  TrainingReport report = result.report;
  report.steps_per_second = static_cast<double>(result.steps) / std::max(seconds, 1e-9);
  report.update_seconds = std::chrono::duration<double>(now - update_start).count();
  report.regrants = static_cast<uint32_t>(regrants_);
  report.checkpoint_seconds = checkpoint_seconds_;
  report.checkpoint_write_seconds = checkpoints_.last_seconds();
  record(report);
  progress_rate_.add(seconds, 1);
  const uint64_t iteration = trainer_->progress().iteration;
  const auto iterations = static_cast<uint64_t>(trainer().iterations());
  const double eta = progress_rate_.seconds_for(static_cast<double>(iterations - iteration));
  char line[512];
  std::snprintf(line, sizeof line,
                "learner: iteration %lu/%lu%s, %lu env steps, %.0f steps/s, mean return %.1f (%u "
                "episodes)",
                static_cast<unsigned long>(iteration), static_cast<unsigned long>(iterations),
                result.note.c_str(), static_cast<unsigned long>(report.env_steps),
                report.steps_per_second, report.mean_return, report.episodes);
  std::string message = line;
  if (report.sa_eps > 0 || report.sa_regularizer != 0)
    message += ", SA regularizer " + std::to_string(report.sa_regularizer) + " at eps " +
               std::to_string(report.sa_eps);
  std::snprintf(line, sizeof line, ", ETA %.0f s", eta);
  log_message(LogLevel::kInfo, message + line);
  const bool done = trainer().done();
  if (!settings_.checkpoint_dir.empty() &&
      (iteration % static_cast<uint64_t>(settings_.checkpoint_every) == 0 || done)) {
    // On the training thread only the copy; the files are written in the background (the last
    // iteration's before the run reports done, so a finished run's checkpoint is complete).
    const Time checkpoint_start = Clock::now();
    save_in_background(settings_.checkpoint_dir);
    checkpoint_seconds_ = std::chrono::duration<double>(Clock::now() - checkpoint_start).count();
    if (done) checkpoints_.wait();
  }
  report_start_ = Clock::now();
  if (!done) {
    begin_iteration();
    return;
  }
  std::snprintf(line, sizeof line, "learner: done after %lu iterations (%.1f s)",
                static_cast<unsigned long>(iterations), seconds_since_start());
  log_message(LogLevel::kInfo, line);
  iteration_.begin({});
  publish_policy();
  host_.finished();
}

void OnPolicyCoordinator::fill_status(CoordinatorStatus& s) const {
  s.received_steps = iteration_.received();
  s.unassigned_steps = iteration_.unassigned();
}

}  // namespace sa_rl::algorithms
