#pragma once

// What the learner reports after each iteration (on-policy) or publish_every updates
// (off-policy): the TrainStats message's fields in the core, and the training curve the
// checkpoints keep (train_stats.csv, one row per report).

#include <cstdint>
#include <limits>
#include <string>

namespace sa_rl::algorithms {

struct TrainingReport {
  uint64_t iteration = 0, policy_version = 0, env_steps = 0;
  double steps_per_second = 0;
  double mean_return = std::numeric_limits<double>::quiet_NaN();  // NaN: no episode finished
  uint32_t episodes = 0;
  double policy_loss = 0, value_loss = 0, entropy = 0, approx_kl = 0, clip_fraction = 0;
  double update_seconds = 0;
  double sa_regularizer = 0, sa_eps = 0, sa_seconds = 0;
  uint32_t actors = 0, regrants = 0;
  double checkpoint_seconds = 0, checkpoint_write_seconds = 0;
  uint64_t updates = 0;
  double update_ratio = 0, updates_per_second = 0;
  uint64_t replay_size = 0;
  double q_mean = 0;
  std::string atla_role;  // ATLA: "agent" or "adversary"; "" otherwise
};

// train_stats.csv: its header, and a row with the training seconds so far.
std::string train_stats_csv_header();
std::string train_stats_csv_row(const TrainingReport& r, double seconds);

// The curve of a run: rows added as reports come, and on resume the rows up to the resumed
// iteration with the training seconds the earlier processes spent.
class TrainingCurve {
 public:
  void add(const TrainingReport& r, double seconds_this_process);
  // From a checkpoint's train_stats.csv (absent or of another layout: an empty curve); rows of
  // later iterations (written after the checkpoint's state) are dropped.
  void restore(const std::string& csv, uint64_t up_to_iteration);
  const std::string& csv() const { return csv_; }
  double seconds_before() const { return seconds_before_; }

 private:
  std::string csv_;
  double seconds_before_ = 0;
};

}  // namespace sa_rl::algorithms
