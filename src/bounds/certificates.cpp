#include "sa_rl/bounds/certificates.h"

#include <cmath>
#include <stdexcept>

#include "sa_rl/common/error.h"

namespace sa_rl::bounds {

template <typename T>
Var<T> gaussian_kl_upper_bound(const OutputBounds<T>& b, Var<T> clean_mean, Var<T> log_std) {
  Var<T> deviation = maximum(abs(b.lower - clean_mean), abs(b.upper - clean_mean));
  Var<T> two_var = exp(log_std * T(2)) * T(2);
  return row_sum(square(deviation) / two_var);
}

ActionChangeBounds action_change_bounds(const nn::Matrix& lower, const nn::Matrix& upper,
                                        const nn::Matrix& clean) {
  if (lower.rows() != clean.rows() || lower.cols() != clean.cols() ||
      upper.rows() != clean.rows() || upper.cols() != clean.cols()) {
    throw std::invalid_argument("action_change_bounds: shapes differ");
  }
  const Eigen::MatrixXd d = (upper - clean).cwiseMax(clean - lower).cwiseMax(0.0f).cast<double>();
  ActionChangeBounds out;
  out.l1 = d.rowwise().sum();
  out.l2 = d.rowwise().norm();
  out.linf = d.rowwise().maxCoeff();
  out.range = (upper - lower).cast<double>().rowwise().sum() / static_cast<double>(clean.cols());
  return out;
}

template <typename T>
Specification<T> greedy_action_specification(const MatrixT<T>& q, std::vector<int>* greedy) {
  const Eigen::Index n = q.rows(), a = q.cols();
  if (a < 2) throw std::invalid_argument("greedy_action_specification: needs at least 2 actions");
  MatrixT<T> c = MatrixT<T>::Zero(n * (a - 1), a);
  const std::vector<int> best_of = argmax_rows(q);
  if (greedy != nullptr) *greedy = best_of;
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Index best = best_of[static_cast<size_t>(i)];
    Eigen::Index row = i * (a - 1);
    for (Eigen::Index j = 0; j < a; ++j) {
      if (j == best) continue;
      c(row, j) = 1;
      c(row, best) = -1;
      ++row;
    }
  }
  return Specification<T>::per_sample_rows(std::move(c), static_cast<int>(a - 1));
}

ActionCertification certify_greedy_actions(const nn::Network& q, const nn::Matrix& states,
                                           const InputBox<float>& box, Method method,
                                           const AlphaCrownOptions& alpha) {
  ActionCertification out;
  out.certified.assign(static_cast<size_t>(states.rows()), 1);
  out.worst_margin = Eigen::VectorXd::Constant(states.rows(), -INFINITY);
  const nn::Matrix qv = q.predict(states);
  if (q.output_size() < 2) {
    out.greedy.assign(static_cast<size_t>(states.rows()), 0);
    out.rate = 1.0;
    return out;
  }
  const Specification<float> spec = greedy_action_specification(qv, &out.greedy);
  Tape<float> tape(false);
  const nn::Matrix upper =
      compute_bounds(tape, q, box, method, &spec, nullptr, alpha).upper.value();
  int certified = 0;
  for (Eigen::Index i = 0; i < upper.rows(); ++i) {
    out.worst_margin(i) = upper.row(i).maxCoeff();
    out.certified[i] = out.worst_margin(i) <= 0;
    certified += out.certified[i];
  }
  out.rate = states.rows() > 0 ? certified / static_cast<double>(states.rows()) : 0.0;
  return out;
}

template Var<float> gaussian_kl_upper_bound(const OutputBounds<float>&, Var<float>, Var<float>);
template Var<double> gaussian_kl_upper_bound(const OutputBounds<double>&, Var<double>, Var<double>);
template Specification<float> greedy_action_specification(const MatrixT<float>&, std::vector<int>*);
template Specification<double> greedy_action_specification(const MatrixT<double>&,
                                                           std::vector<int>*);

InputBox<float> scaled_box(const nn::Matrix& states, double eps, const std::vector<float>& scale,
                           std::optional<std::pair<float, float>> clip) {
  if (!(eps >= 0) || !std::isfinite(eps)) throw InputError("eps: expected a finite number >= 0");
  std::vector<float> radius(static_cast<size_t>(states.cols()), static_cast<float>(eps));
  if (!scale.empty()) {
    if (static_cast<Eigen::Index>(scale.size()) != states.cols()) {
      throw InputError("eps_scale: " + std::to_string(scale.size()) + " entries for " +
                       std::to_string(states.cols()) + " dimensions");
    }
    for (size_t i = 0; i < radius.size(); ++i) {
      if (!(scale[i] >= 0)) throw InputError("eps_scale: expected entries >= 0");
      radius[i] = static_cast<float>(eps * scale[i]);
    }
  }
  return linf_box<float>(states, radius, clip);
}

ActionChangeBounds certify_action_change(const nn::Network& actor, const nn::Matrix& states,
                                         const InputBox<float>& box, Method method,
                                         const AlphaCrownOptions& alpha) {
  Tape<float> tape(false);
  const nn::Activation head = actor.layers().back().activation;
  const OutputBounds<float> b =
      method == Method::kIbp || head == nn::Activation::kIdentity
          ? compute_bounds(tape, actor, box, method, nullptr, nullptr, alpha)
          : monotone_head_bounds(tape, actor, box, 0.0f, method, nullptr, alpha);
  return action_change_bounds(b.lower.value(), b.upper.value(), actor.predict(states));
}

}  // namespace sa_rl::bounds
