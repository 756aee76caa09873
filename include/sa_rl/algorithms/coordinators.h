#pragma once

// The two families' coordinators (learner_coordinator.h says what each does); built by
// LearnerCoordinator::make from the trainer's family.

#include <condition_variable>
#include <thread>

#include "sa_rl/algorithms/learner_coordinator.h"
#include "sa_rl/algorithms/rate_limiter.h"
#include "sa_rl/common/stats.h"

namespace sa_rl::algorithms {

class OnPolicyCoordinator final : public LearnerCoordinator {
 public:
  OnPolicyCoordinator(std::unique_ptr<Trainer> trainer, CoordinatorSettings settings,
                      LearnerHost& host);

 private:
  void start_locked() override;
  bool over() const override { return trainer().done(); }
  int rollout_action_size() const override { return trainer().rollout_action_size(); }
  bool admissible(const ActorReport& report) override;
  void joined(const ActorReport& report) override;
  void departed(const StreamId& gone, const char* why) override;
  void check_stalls(Time now) override;
  void take(const RolloutHeader& header, StepChunk chunk, Time now) override;
  void loaded() override;
  void fill_status(CoordinatorStatus& status) const override;

  OnPolicyTrainer& trainer() const { return static_cast<OnPolicyTrainer&>(*trainer_); }
  // A new version: its steps granted to the live actors, then published.
  void begin_iteration();
  // The stream delivers nothing more this version: its grant shrinks to what it delivered and
  // the rest goes to `takers`.
  void end_stream(const StreamId& stream, const std::string& why, const LiveActors& takers);
  void run_iteration();

  OnPolicyIteration iteration_;
  long regrants_ = 0;  // this iteration's
  bool running_ = false;
  RecentRate progress_rate_{120.0};  // iterations per second: the ETA
};

class OffPolicyCoordinator final : public LearnerCoordinator {
 public:
  OffPolicyCoordinator(std::unique_ptr<Trainer> trainer, CoordinatorSettings settings,
                       LearnerHost& host);
  ~OffPolicyCoordinator() override;

 private:
  void start_locked() override;
  void stop_threads() override;
  bool over() const override { return done_; }
  int rollout_action_size() const override { return action_size_; }
  bool admissible(const ActorReport& report) override;
  void joined(const ActorReport& report) override;
  void heard(const ActorReport& report) override;
  void departed(const StreamId& gone, const char* why) override;
  void take(const RolloutHeader& header, StepChunk chunk, Time now) override;
  void loaded() override;
  void check_stalls(Time now) override;  // off-policy: publishes credits a change left pending

  OffPolicyTrainer& trainer() const { return static_cast<OffPolicyTrainer&>(*trainer_); }
  void update_loop();
  // The run is complete: the last evaluation, version, report and checkpoint. Under `lock`.
  void finish_run(std::unique_lock<std::mutex>& lock, const OffPolicyStats& stats,
                  double update_seconds, long updates);
  void report(const OffPolicyStats& stats, double update_seconds, long updates);
  // Publishes the credits, or leaves them pending within credits_interval of the last message.
  void publish_credits();
  void redistribute_credits();
  // Model selection: deterministic episodes of the current policy on a thread of their own.
  void start_evaluation();
  void join_evaluation(std::unique_lock<std::mutex>& lock);

  int action_size_ = 0;
  StepCredits credits_;
  Time credits_sent_{};            // the last step-credit message
  bool credits_pending_ = false;  // a change not yet published
  std::condition_variable data_arrived_;
  bool stop_updates_ = false, done_ = false, evaluating_ = false;
  uint64_t report_steps_ = 0;  // env steps at the last report
  double report_returns_ = 0;  // episodes finished since the last report
  unsigned report_episodes_ = 0;
  RecentRate progress_rate_{120.0};  // env steps per second: the ETA
  std::thread update_thread_, eval_thread_;
};

}  // namespace sa_rl::algorithms
