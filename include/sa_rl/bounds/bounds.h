#pragma once

// Bounds on a network's outputs over a box of inputs: interval bound propagation (IBP), CROWN
// (backward linear relaxation, intermediate bounds by CROWN itself) and CROWN-IBP (IBP
// intermediate bounds, CROWN for the output), and the mix beta * IBP + (1 - beta) * B used in
// training. Every quantity is a tape operation, so any scalar function of the bounds has
// gradients with respect to the network's parameters (the convex-relaxation regularizers of
// SA-PPO, SA-DDPG and SA-DQN minimize such functions).
//
// Relaxations: ReLU: upper line through (l, 0) and (u, u); lower line y = a x with a = 1 if
// u > -l else 0 (CROWN's adaptive choice). tanh: CROWN's (auto_LiRPA's) lines: on a convex piece
// (u <= 0) the secant above and the tangent at the midpoint below; on a concave piece (l >= 0)
// the reverse; across 0 the secant on each side where it is sound, else the tangent through the
// far end point, at a tabulated point (tanh_relaxation).

#include <optional>
#include <string>

#include "sa_rl/nn/network.h"

namespace sa_rl::bounds {

using nn::MatrixT;
using nn::Tape;
using nn::Var;

enum class Method { kIbp, kCrownIbp, kCrown, kAlphaCrown };

// alpha-CROWN ("CROWN-Optimized"): CROWN's intermediate intervals, then the output bound's
// relaxation optimized per neuron and per bounded quantity (each sample's each output or
// specification row, each side): tanh tangent points (within [l, u] on one-sided pieces, left
// of / right of CROWN's tabulated points across zero) and ReLU lower slopes (in [0, 1]), by Adam
// on the bound itself. The result is the tightest bound met (CROWN's included): never looser
// than crown, sound for every iterate. No parameter gradients.
struct AlphaCrownOptions {
  int iterations = 20;         // Adam steps (auto_LiRPA's default)
  double learning_rate = 0.5;  // auto_LiRPA's for these parameters
};

// Keeps the optional arguments out of template deduction, so nullptr can be passed for them.
template <typename T>
struct NonDeduced {
  using type = T;
};
template <typename T>
using NonDeducedT = typename NonDeduced<T>::type;

std::string to_string(Method m);  // "ibp", "crown-ibp", "crown", "alpha-crown"
// Throws InputError listing the valid names.
Method method_from_string(const std::string& name);

// One neuron's tanh relaxation on [l, u] as crown and crown-ibp use it:
// lower_slope x + lower_bias <= tanh(x) <= upper_slope x + upper_bias on [l, u].
struct LinearRelaxation {
  double upper_slope, upper_bias, lower_slope, lower_bias;
};
LinearRelaxation tanh_relaxation(double l, double u);

// A box of inputs per sample (batch x input).
template <typename T>
struct InputBox {
  MatrixT<T> lower, upper;
};

// The l-inf ball of per-dimension radius around each row of x, intersected with [lo, hi] when
// `clip` is given. `radius` has one entry per input dimension (e.g. eps * std in raw units).
template <typename T>
InputBox<T> linf_box(const MatrixT<T>& x, const std::vector<T>& radius,
                     std::optional<std::pair<T, T>> clip = std::nullopt);
template <typename T>
InputBox<T> linf_box(const MatrixT<T>& x, T radius,
                     std::optional<std::pair<T, T>> clip = std::nullopt);

// What to bound: C f(x). `matrix` is K x outputs for all samples (shared) or (batch*K) x outputs,
// K rows per sample in sample order (per_sample).
template <typename T>
struct Specification {
  MatrixT<T> matrix;
  int rows_per_sample = 0;
  bool per_sample = false;

  static Specification shared(MatrixT<T> c) {
    const int k = static_cast<int>(c.rows());
    return {std::move(c), k, false};
  }
  static Specification per_sample_rows(MatrixT<T> c, int k) { return {std::move(c), k, true}; }
};

// batch x K (K = outputs without a specification).
template <typename T>
struct OutputBounds {
  Var<T> lower, upper;
};

// Bounds of net (or of C net) over the box. If `grad` is given (sized like the parameters),
// tape.backward() adds the parameter gradients into it (not for alpha-crown: invalid_argument).
template <typename T>
OutputBounds<T> compute_bounds(Tape<T>& tape, const nn::BasicNetwork<T>& net,
                               const InputBox<T>& box, Method method,
                               const NonDeducedT<Specification<T>>* spec = nullptr,
                               NonDeducedT<std::vector<T>>* grad = nullptr,
                               const AlphaCrownOptions& alpha = {});

// beta * IBP + (1 - beta) * `inner` (CROWN-IBP or CROWN), for both bounds; sound for any beta in
// [0, 1]. IBP's intermediate bounds are shared with CROWN-IBP.
template <typename T>
OutputBounds<T> mixed_bounds(Tape<T>& tape, const nn::BasicNetwork<T>& net, const InputBox<T>& box,
                             NonDeducedT<T> beta, Method inner,
                             const NonDeducedT<Specification<T>>* spec = nullptr,
                             NonDeducedT<std::vector<T>>* grad = nullptr);

// The same for a network whose last activation is elementwise monotone (tanh, ReLU), without a
// specification: the pre-activation of the last layer is bounded (beta * IBP + (1 - beta) *
// `inner`; beta = 1: IBP alone), then the activation is applied to both ends. Tighter than
// relaxing the last activation, and what the SA-DDPG reference does (tanh outside the bounded
// module). inner alpha-crown: only with beta = 0, without gradients.
template <typename T>
OutputBounds<T> monotone_head_bounds(Tape<T>& tape, const nn::BasicNetwork<T>& net,
                                     const InputBox<T>& box, NonDeducedT<T> beta, Method inner,
                                     NonDeducedT<std::vector<T>>* grad = nullptr,
                                     const AlphaCrownOptions& alpha = {});

}  // namespace sa_rl::bounds
