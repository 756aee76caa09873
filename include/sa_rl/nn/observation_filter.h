#pragma once

// The reference implementation's state normalizer (its ZFilter): a running mean/std per
// observation dimension (Welford), then (x - mean) / (std + 1e-8) clipped to [-clip, clip].

#include <cstdint>
#include <vector>

#include "sa_rl/nn/tape.h"

namespace sa_rl::nn {

class RunningMeanStd {
 public:
  explicit RunningMeanStd(int size = 0);
  void push(const float* x);
  int size() const { return static_cast<int>(mean_.size()); }
  uint64_t count() const { return count_; }
  const std::vector<double>& mean() const { return mean_; }
  // Sum of squared deviations (Welford's M2).
  const std::vector<double>& m2() const { return m2_; }
  // Sample variance M2 / (n - 1); with fewer than two samples, mean^2 (as the reference does).
  double variance(int i) const;
  double std(int i) const;
  // Throws std::invalid_argument if the sizes differ or m2 has a negative entry.
  void restore(uint64_t count, std::vector<double> mean, std::vector<double> m2);

 private:
  uint64_t count_ = 0;
  std::vector<double> mean_, m2_;
};

class ObservationFilter {
 public:
  ObservationFilter() = default;
  ObservationFilter(int size, double clip);

  // Normalizes each row of `obs` in place; when not frozen, each row first updates the
  // statistics (in row order, so results do not depend on batching).
  void apply(Matrix& obs);
  // Normalizes without touching the statistics, whatever the frozen flag.
  Matrix normalize(const Matrix& obs) const;

  void set_frozen(bool frozen) { frozen_ = frozen; }
  bool frozen() const { return frozen_; }
  double clip() const { return clip_; }
  int size() const { return stats_.size(); }
  // Per-dimension std + 1e-8: the scale from normalized back to raw observation units.
  std::vector<double> scale() const;
  RunningMeanStd& stats() { return stats_; }
  const RunningMeanStd& stats() const { return stats_; }

 private:
  void check_size(const Matrix& obs) const;
  void normalize_row(float* row) const;

  RunningMeanStd stats_;
  double clip_ = 10.0;
  bool frozen_ = false;
};

}  // namespace sa_rl::nn
