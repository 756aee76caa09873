#include "sa_rl/bounds/bounds.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <vector>

#include "sa_rl/bounds/detail/alpha_crown.h"
#include "sa_rl/bounds/detail/propagator.h"
#include "sa_rl/bounds/detail/relaxations.h"
#include "sa_rl/common/error.h"

// The public entry points; the relaxations, the passes and alpha-CROWN are in detail/ and
// alpha_crown.cpp.

namespace sa_rl::bounds {

using namespace detail;  // NOLINT(build/namespaces): this file's own internals

std::string to_string(Method m) {
  switch (m) {
    case Method::kIbp:
      return "ibp";
    case Method::kCrownIbp:
      return "crown-ibp";
    case Method::kCrown:
      return "crown";
    case Method::kAlphaCrown:
      return "alpha-crown";
  }
  return "?";
}

Method method_from_string(const std::string& name) {
  if (name == "ibp") return Method::kIbp;
  if (name == "crown-ibp") return Method::kCrownIbp;
  if (name == "crown") return Method::kCrown;
  if (name == "alpha-crown") return Method::kAlphaCrown;
  throw InputError("unknown bound method '" + name +
                   "' (expected ibp, crown-ibp, crown or alpha-crown)");
}

template <typename T>
InputBox<T> linf_box(const MatrixT<T>& x, const std::vector<T>& radius,
                     std::optional<std::pair<T, T>> clip) {
  if (static_cast<Index>(radius.size()) != x.cols()) {
    throw std::invalid_argument("linf_box: " + std::to_string(radius.size()) + " radii for " +
                                std::to_string(x.cols()) + " input dimensions");
  }
  const Eigen::Map<const Eigen::Array<T, 1, Eigen::Dynamic>> r(radius.data(), x.cols());
  for (Index j = 0; j < x.cols(); ++j) {
    if (!(r(j) >= 0)) throw std::invalid_argument("linf_box: radius must be >= 0");
  }
  InputBox<T> box{x, x};
  box.lower.array().rowwise() -= r;
  box.upper.array().rowwise() += r;
  if (clip) {
    box.lower = box.lower.cwiseMax(clip->first).cwiseMin(clip->second);
    box.upper = box.upper.cwiseMax(clip->first).cwiseMin(clip->second);
  }
  return box;
}

template <typename T>
InputBox<T> linf_box(const MatrixT<T>& x, T radius, std::optional<std::pair<T, T>> clip) {
  return linf_box(x, std::vector<T>(static_cast<size_t>(x.cols()), radius), clip);
}

LinearRelaxation tanh_relaxation(double l, double u) {
  if (!(l <= u)) throw std::invalid_argument("tanh_relaxation: needs l <= u");
  const double tl = std::tanh(l), tu = std::tanh(u), tm = std::tanh((l + u) / 2);
  double cross[4], out[4];
  crossing_tangents_row(TanhTangentTable<double>::instance().lines(), &l, &u, cross, 1);
  tanh_lines_row(&l, &u, &tl, &tu, &tm, cross, out, 1);
  return {out[kUpperSlope], out[kUpperBias], out[kLowerSlope], out[kLowerBias]};
}

namespace {

// beta * IBP + (1 - beta) * inner; IBP's intermediate bounds are shared with CROWN-IBP.
template <typename T>
OutputBounds<T> mix(Propagator<T>& p, T beta, Method inner, const Specification<T>* spec) {
  const OutputBounds<T> ibp = p.ibp_output(spec);
  if (beta == 1) return ibp;
  const OutputBounds<T> other = bounds_by(p, inner, spec);
  if (beta == 0) return other;
  return OutputBounds<T>{ibp.lower * beta + other.lower * (T(1) - beta),
                         ibp.upper * beta + other.upper * (T(1) - beta)};
}

}  // namespace

template <typename T>
OutputBounds<T> compute_bounds(Tape<T>& tape, const BasicNetwork<T>& net, const InputBox<T>& box,
                               Method method, const NonDeducedT<Specification<T>>* spec,
                               NonDeducedT<std::vector<T>>* grad, const AlphaCrownOptions& alpha) {
  if (method == Method::kAlphaCrown) {
    if (grad != nullptr)
      throw std::invalid_argument("bounds: alpha-crown has no parameter gradients");
    return alpha_crown_in_chunks(tape, net, box, spec, alpha, false);
  }
  return in_chunks(tape, box, spec,
                   [&](Tape<T>& t, const InputBox<T>& b, const Specification<T>* s) {
                     Propagator<T> p(t, net, b, grad);
                     return bounds_by(p, method, s);
                   });
}

template <typename T>
OutputBounds<T> mixed_bounds(Tape<T>& tape, const BasicNetwork<T>& net, const InputBox<T>& box,
                             NonDeducedT<T> beta, Method inner,
                             const NonDeducedT<Specification<T>>* spec,
                             NonDeducedT<std::vector<T>>* grad) {
  if (!(beta >= 0 && beta <= 1))
    throw std::invalid_argument("mixed_bounds: beta must be in [0, 1]");
  if (inner == Method::kIbp || inner == Method::kAlphaCrown)
    throw std::invalid_argument("mixed_bounds: inner must be crown or crown-ibp");
  return in_chunks(tape, box, spec,
                   [&](Tape<T>& t, const InputBox<T>& b, const Specification<T>* s) {
                     Propagator<T> p(t, net, b, grad);
                     return mix(p, beta, inner, s);
                   });
}

template <typename T>
OutputBounds<T> monotone_head_bounds(Tape<T>& tape, const BasicNetwork<T>& net,
                                     const InputBox<T>& box, NonDeducedT<T> beta, Method inner,
                                     NonDeducedT<std::vector<T>>* grad,
                                     const AlphaCrownOptions& alpha) {
  if (!(beta >= 0 && beta <= 1))
    throw std::invalid_argument("monotone_head_bounds: beta must be in [0, 1]");
  if (inner == Method::kIbp)
    throw std::invalid_argument("monotone_head_bounds: inner must be crown or crown-ibp");
  if (net.layers().empty()) throw std::invalid_argument("monotone_head_bounds: empty network");
  const Activation head = net.layers().back().activation;
  if (head != Activation::kTanh && head != Activation::kRelu && head != Activation::kIdentity)
    throw std::invalid_argument("monotone_head_bounds: the last activation is not monotone");
  const Specification<T>* none = nullptr;
  if (inner == Method::kAlphaCrown) {
    if (beta != 0 || grad != nullptr)
      throw std::invalid_argument(
          "monotone_head_bounds: alpha-crown only with beta 0 and without gradients");
    const OutputBounds<T> pre = alpha_crown_in_chunks(tape, net, box, none, alpha, true);
    return {nn::activate(pre.lower, head), nn::activate(pre.upper, head)};
  }
  const OutputBounds<T> pre =
      in_chunks(tape, box, none, [&](Tape<T>& t, const InputBox<T>& b, const Specification<T>*) {
        Propagator<T> p(t, net, b, grad, true);
        return mix(p, beta, inner, none);
      });
  return {nn::activate(pre.lower, head), nn::activate(pre.upper, head)};
}

#define SA_RL_INSTANTIATE_BOUNDS(T)                                                                \
  template InputBox<T> linf_box(const MatrixT<T>&, const std::vector<T>&,                          \
                                std::optional<std::pair<T, T>>);                                   \
  template InputBox<T> linf_box(const MatrixT<T>&, T, std::optional<std::pair<T, T>>);             \
  template OutputBounds<T> compute_bounds<T>(Tape<T>&, const BasicNetwork<T>&, const InputBox<T>&, \
                                             Method, const Specification<T>*, std::vector<T>*,     \
                                             const AlphaCrownOptions&);                            \
  template OutputBounds<T> monotone_head_bounds<T>(Tape<T>&, const BasicNetwork<T>&,               \
                                                   const InputBox<T>&, T, Method, std::vector<T>*, \
                                                   const AlphaCrownOptions&);                      \
  template OutputBounds<T> mixed_bounds<T>(Tape<T>&, const BasicNetwork<T>&, const InputBox<T>&,   \
                                           T, Method, const Specification<T>*, std::vector<T>*);

SA_RL_INSTANTIATE_BOUNDS(float)
SA_RL_INSTANTIATE_BOUNDS(double)

}  // namespace sa_rl::bounds
