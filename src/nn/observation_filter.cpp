#include "sa_rl/nn/observation_filter.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace sa_rl::nn {

namespace {
constexpr double kStdEpsilon = 1e-8;
}

RunningMeanStd::RunningMeanStd(int size) : mean_(size, 0.0), m2_(size, 0.0) {}

void RunningMeanStd::push(const float* x) {
  ++count_;
  const double n = static_cast<double>(count_);
  for (size_t i = 0; i < mean_.size(); ++i) {
    const double xi = x[i];
    const double delta = xi - mean_[i];
    mean_[i] += delta / n;
    m2_[i] += delta * (xi - mean_[i]);
  }
}

double RunningMeanStd::variance(int i) const {
  return count_ > 1 ? m2_[i] / static_cast<double>(count_ - 1) : mean_[i] * mean_[i];
}

double RunningMeanStd::std(int i) const { return std::sqrt(variance(i)); }

void RunningMeanStd::restore(uint64_t count, std::vector<double> mean, std::vector<double> m2) {
  if (mean.size() != m2.size()) {
    throw std::invalid_argument("observation filter: mean and m2 sizes differ");
  }
  for (double v : m2) {
    if (!(v >= 0.0)) throw std::invalid_argument("observation filter: negative or NaN m2");
  }
  count_ = count;
  mean_ = std::move(mean);
  m2_ = std::move(m2);
}

ObservationFilter::ObservationFilter(int size, double clip) : stats_(size), clip_(clip) {
  if (!(clip > 0)) throw std::invalid_argument("observation filter: clip must be positive");
}

std::vector<double> ObservationFilter::scale() const {
  std::vector<double> s(stats_.size());
  for (int i = 0; i < stats_.size(); ++i) s[i] = stats_.std(i) + kStdEpsilon;
  return s;
}

void ObservationFilter::check_size(const Matrix& obs) const {
  if (obs.cols() != size()) {
    throw std::invalid_argument("observation filter: observation has " +
                                std::to_string(obs.cols()) + " dimensions, expected " +
                                std::to_string(size()));
  }
}

void ObservationFilter::normalize_row(float* row) const {
  for (int i = 0; i < size(); ++i) {
    const double z = (row[i] - stats_.mean()[i]) / (stats_.std(i) + kStdEpsilon);
    row[i] = static_cast<float>(std::clamp(z, -clip_, clip_));
  }
}

void ObservationFilter::apply(Matrix& obs) {
  check_size(obs);
  for (Eigen::Index r = 0; r < obs.rows(); ++r) {
    if (!frozen_) stats_.push(obs.row(r).data());
    normalize_row(obs.row(r).data());
  }
}

Matrix ObservationFilter::normalize(const Matrix& obs) const {
  check_size(obs);
  Matrix out = obs;
  for (Eigen::Index r = 0; r < out.rows(); ++r) normalize_row(out.row(r).data());
  return out;
}

}  // namespace sa_rl::nn
