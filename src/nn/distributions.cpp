#include "sa_rl/nn/distributions.h"

#include <cmath>
#include <stdexcept>

namespace sa_rl::nn {
namespace {
constexpr double kLog2Pi = 1.8378770664093454835606594728112;
}

template <typename T>
Var<T> gaussian_log_prob(Var<T> mean, Var<T> log_std, Var<T> actions) {
  const T dims = static_cast<T>(mean.cols());
  Var<T> z = (actions - mean) / exp(log_std);
  return row_sum(square(z)) * T(-0.5) - sum(log_std) - T(0.5 * kLog2Pi) * dims;
}

template <typename T>
Var<T> gaussian_entropy(Var<T> log_std) {
  const T dims = static_cast<T>(log_std.cols());
  return sum(log_std) + T(0.5 * (1.0 + kLog2Pi)) * dims;
}

template <typename T>
Var<T> gaussian_kl(Var<T> mean_p, Var<T> log_std_p, Var<T> mean_q, Var<T> log_std_q) {
  // sum_i log(sq/sp) + (sp^2 + (mp - mq)^2) / (2 sq^2) - 1/2
  Var<T> var_p = exp(log_std_p * T(2));
  Var<T> var_q = exp(log_std_q * T(2));
  Var<T> per_dim = (log_std_q - log_std_p) + (var_p + square(mean_p - mean_q)) / (var_q * T(2));
  return row_sum(per_dim) - T(0.5) * static_cast<T>(mean_p.cols());
}

template <typename T>
MatrixT<T> gaussian_sample(const MatrixT<T>& mean, const MatrixT<T>& log_std, Rng& rng) {
  if (log_std.rows() != 1 || log_std.cols() != mean.cols()) {
    throw std::invalid_argument("gaussian_sample: log_std must be 1 x action size");
  }
  MatrixT<T> out(mean.rows(), mean.cols());
  for (Eigen::Index i = 0; i < mean.rows(); ++i) {
    for (Eigen::Index j = 0; j < mean.cols(); ++j) {
      out(i, j) = mean(i, j) + std::exp(log_std(0, j)) * static_cast<T>(rng.normal());
    }
  }
  return out;
}

template <typename T>
Var<T> categorical_log_prob(Var<T> logits, const std::vector<int>& actions) {
  return gather(log_softmax(logits), actions);
}

template <typename T>
Var<T> categorical_entropy(Var<T> logits) {
  Var<T> logp = log_softmax(logits);
  return -row_sum(exp(logp) * logp);
}

template <typename T>
Var<T> categorical_kl(Var<T> logits_p, Var<T> logits_q) {
  Var<T> logp = log_softmax(logits_p);
  Var<T> logq = log_softmax(logits_q);
  return row_sum(exp(logp) * (logp - logq));
}

template <typename T>
std::vector<int> categorical_sample(const MatrixT<T>& logits, Rng& rng) {
  std::vector<int> out(logits.rows());
  for (Eigen::Index i = 0; i < logits.rows(); ++i) {
    const T m = logits.row(i).maxCoeff();
    const Eigen::Array<T, 1, Eigen::Dynamic> w = (logits.row(i).array() - m).exp();
    double u = rng.uniform() * static_cast<double>(w.sum());
    int k = 0;
    for (; k + 1 < w.size(); ++k) {
      u -= static_cast<double>(w(k));
      if (u < 0) break;
    }
    out[i] = k;
  }
  return out;
}

#define SA_RL_INSTANTIATE_DISTRIBUTIONS(T)                                         \
  template Var<T> gaussian_log_prob(Var<T>, Var<T>, Var<T>);                       \
  template Var<T> gaussian_entropy(Var<T>);                                        \
  template Var<T> gaussian_kl(Var<T>, Var<T>, Var<T>, Var<T>);                     \
  template MatrixT<T> gaussian_sample(const MatrixT<T>&, const MatrixT<T>&, Rng&); \
  template Var<T> categorical_log_prob(Var<T>, const std::vector<int>&);           \
  template Var<T> categorical_entropy(Var<T>);                                     \
  template Var<T> categorical_kl(Var<T>, Var<T>);                                  \
  template std::vector<int> categorical_sample(const MatrixT<T>&, Rng&);

SA_RL_INSTANTIATE_DISTRIBUTIONS(float)
SA_RL_INSTANTIATE_DISTRIBUTIONS(double)

}  // namespace sa_rl::nn
