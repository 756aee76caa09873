#pragma once

// The bounds' relaxations, internal to src/bounds (bounds.cpp, alpha_crown.cpp): the fused
// operations of the backward (CROWN) pass and each activation's linear lines over an interval
// (ReLU; tanh by the tangent table). Templates over float and double, inline here.

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "sa_rl/bounds/bounds.h"

namespace sa_rl::bounds::detail {

using Eigen::Index;
using nn::Activation;

template <typename T>
using Mat = MatrixT<T>;

// ---- fused operations of the backward (CROWN) pass ---------------------------------------------
// Lambda holds K rows of linear coefficients per sample (row r belongs to sample r / K); the
// per-neuron lines are per sample, packed as [upper slope | upper bias | lower slope | lower bias]
// (batch x 4n). These run on the largest matrices of the method, so they read the lines in place
// instead of materializing repeated slopes and positive/negative parts.

enum LinePart : Index { kUpperSlope = 0, kUpperBias = 1, kLowerSlope = 2, kLowerBias = 3 };

// One layer's relaxation: upper a_u x + b_u >= act(x), lower a_l x + b_l <= act(x) on [l, u].
template <typename T>
struct Lines {
  Var<T> packed;  // batch x 4n
  Index n = 0;
};

// Row kernels, branch-free with the conditions inline so that GCC vectorizes them (Eigen 3.4's
// select on boolean masks runs element by element with branches).
// out[j] = l[j] * (l[j] >= 0 ? pos[j] : neg[j])
template <typename T>
void signed_product(const T* __restrict l, const T* __restrict pos, const T* __restrict neg,
                    T* __restrict out, Index n) {
  for (Index j = 0; j < n; ++j) out[j] = l[j] * (l[j] >= 0 ? pos[j] : neg[j]);
}

// Its backward: gl[j] = g[j] * (l[j] >= 0 ? pos[j] : neg[j]) (if gl), gpos[j] += g[j] max(l[j],
// 0), gneg[j] += g[j] min(l[j], 0).
template <typename T>
void signed_product_backward(const T* __restrict l, const T* __restrict pos,
                             const T* __restrict neg, const T* __restrict g, T* __restrict gl,
                             T* __restrict gpos, T* __restrict gneg, Index n) {
  if (gl != nullptr) {
    for (Index j = 0; j < n; ++j) gl[j] = g[j] * (l[j] >= 0 ? pos[j] : neg[j]);
  }
  for (Index j = 0; j < n; ++j) {
    gpos[j] += g[j] * (l[j] >= 0 ? l[j] : T(0));
    gneg[j] += g[j] * (l[j] >= 0 ? T(0) : l[j]);
  }
}

// Backward of out = lambda * (lambda >= 0 ? pos : neg), elementwise (g: rows x n) or summed
// over each row (g: rows x 1), pos and neg being parts of the packed lines. The two operations
// below share it.
template <typename T>
void relax_backward(Tape<T>& tp, Var<T> lambda, const Lines<T>& lines, Index pos, Index neg,
                    Index k, const Mat<T>& g) {
  const Mat<T>& l = tp.value(lambda);
  const Mat<T>& packed = tp.value(lines.packed);
  const Index n = lines.n;
  const bool summed = g.cols() == 1 && l.cols() != 1;
  const bool want_l = tp.requires_grad(lambda);
  Mat<T> gl = want_l ? Mat<T>(l.rows(), l.cols()) : Mat<T>();
  Mat<T> gpacked = Mat<T>::Zero(packed.rows(), packed.cols());
  Eigen::Matrix<T, 1, Eigen::Dynamic> gr(l.cols());
  for (Index r = 0; r < l.rows(); ++r) {
    const Index i = r / k;
    if (summed) gr.setConstant(g(r, 0));
    const T* g_row = summed ? gr.data() : g.row(r).data();
    signed_product_backward(l.row(r).data(), packed.row(i).data() + pos * n,
                            packed.row(i).data() + neg * n, g_row,
                            want_l ? gl.row(r).data() : nullptr, gpacked.row(i).data() + pos * n,
                            gpacked.row(i).data() + neg * n, n);
  }
  if (want_l) tp.accumulate(lambda, gl);
  tp.accumulate(lines.packed, gpacked);
}

// out(r, j) = lambda(r, j) * (lambda(r, j) >= 0 ? pos(r / K, j) : neg(r / K, j))
template <typename T>
Var<T> relax_lambda(Var<T> lambda, const Lines<T>& lines, Index pos, Index neg, Index k) {
  const Mat<T>& lv = lambda.value();
  const Mat<T>& pv = lines.packed.value();
  const Index n = lines.n;
  Mat<T> out(lv.rows(), lv.cols());
  for (Index r = 0; r < lv.rows(); ++r) {
    signed_product(lv.row(r).data(), pv.row(r / k).data() + pos * n, pv.row(r / k).data() + neg * n,
                   out.row(r).data(), n);
  }
  return lambda.tape->record(
      std::move(out), {lambda, lines.packed},
      [lambda, lines, pos, neg, k](Tape<T>& tp, const Mat<T>& g, const Mat<T>&) {
        relax_backward(tp, lambda, lines, pos, neg, k, g);
      });
}

// out(r) = sum_j lambda(r, j) * (lambda(r, j) >= 0 ? pos(r / K, j) : neg(r / K, j))
template <typename T>
Var<T> relax_bias(Var<T> lambda, const Lines<T>& lines, Index pos, Index neg, Index k) {
  const Mat<T>& lv = lambda.value();
  const Mat<T>& pv = lines.packed.value();
  const Index n = lines.n;
  Mat<T> out(lv.rows(), 1);
  Eigen::Matrix<T, 1, Eigen::Dynamic> terms(n);
  for (Index r = 0; r < lv.rows(); ++r) {
    signed_product(lv.row(r).data(), pv.row(r / k).data() + pos * n, pv.row(r / k).data() + neg * n,
                   terms.data(), n);
    out(r, 0) = terms.sum();
  }
  return lambda.tape->record(
      std::move(out), {lambda, lines.packed},
      [lambda, lines, pos, neg, k](Tape<T>& tp, const Mat<T>& g, const Mat<T>&) {
        relax_backward(tp, lambda, lines, pos, neg, k, g);
      });
}

// out(r) = sum_j lambda(r, j) * x(r / K, j)
template <typename T>
Var<T> row_dot_repeated(Var<T> lambda, Var<T> x, Index k) {
  const Mat<T>& lv = lambda.value();
  const Mat<T>& xv = x.value();
  Mat<T> out(lv.rows(), 1);
  for (Index r = 0; r < lv.rows(); ++r) out(r, 0) = lv.row(r).dot(xv.row(r / k));
  return lambda.tape->record(std::move(out), {lambda, x},
                             [lambda, x, k](Tape<T>& tp, const Mat<T>& g, const Mat<T>&) {
                               const Mat<T>& l = tp.value(lambda);
                               const Mat<T>& xv2 = tp.value(x);
                               if (tp.requires_grad(lambda)) {
                                 Mat<T> gl(l.rows(), l.cols());
                                 for (Index r = 0; r < l.rows(); ++r)
                                   gl.row(r) = g(r, 0) * xv2.row(r / k);
                                 tp.accumulate(lambda, gl);
                               }
                               if (tp.requires_grad(x)) {
                                 Mat<T> gx = Mat<T>::Zero(xv2.rows(), xv2.cols());
                                 for (Index r = 0; r < l.rows(); ++r)
                                   gx.row(r / k) += g(r, 0) * l.row(r);
                                 tp.accumulate(x, gx);
                               }
                             });
}

// ---- relaxations ------------------------------------------------------------------------------

template <typename T>
Lines<T> pack(Var<T> upper_slope, Var<T> upper_bias, Var<T> lower_slope, Var<T> lower_bias) {
  return {concat_cols(concat_cols(upper_slope, upper_bias), concat_cols(lower_slope, lower_bias)),
          upper_slope.cols()};
}

template <typename T>
Lines<T> relu_lines(Var<T> l, Var<T> u) {
  Tape<T>& t = *l.tape;
  const Mat<T>& lv = l.value();
  const Mat<T>& uv = u.value();
  const Mat<T> active = (lv.array() >= 0).template cast<T>();
  const Mat<T> unstable = (lv.array() < 0 && uv.array() > 0).template cast<T>();
  // CROWN's adaptive lower slope: 1 where u > -l, else 0 (a choice, not differentiated).
  const Mat<T> adaptive = (unstable.array() > 0 && uv.array() > -lv.array()).template cast<T>();
  Var<T> zero = t.constant(Mat<T>::Zero(lv.rows(), lv.cols()));
  Var<T> one = t.constant(Mat<T>::Ones(lv.rows(), lv.cols()));
  // The division only where it is defined, so that no 0/0 reaches values or gradients.
  Var<T> width = select(unstable, u - l, one);
  Var<T> slope = u / width;
  return pack(select(unstable, slope, t.constant(active)), select(unstable, -(slope * l), zero),
              t.constant(active + adaptive), zero);
}

// Intervals narrower than this use the tangent at the midpoint for both lines: the secant's
// division would be all rounding, and the curvature error is below float resolution.
template <typename T>
constexpr T kNarrow = T(1e-6);

// CROWN's lines across zero where the secant cuts the curve: below, the tangent at the point
// d <= 0 whose tangent passes through (u, tanh u), which then lies under tanh on all of
// (-inf, u]; above, its mirror image (tanh is odd). d depends on u alone. As auto_LiRPA does, it
// is tabulated by bisection for u on a grid of step 0.01 up to 500 and read at the grid point
// after u (further left: still sound), so that our bounds are the verifier's; past the table the
// constant interval bound is used.
template <typename T>
class TanhTangentTable {
 public:
  static const TanhTangentTable& instance() {
    static const TanhTangentTable table;
    return table;
  }

  static constexpr int kPoints = 50005;  // 500 / step, and the verifier's 5 spare entries
  static constexpr T kStep = T(0.01);

  // (slope, bias) pairs of the tangent for u = step * i, i < kPoints, then the past-the-table
  // line (0, -1), the constant bound of tanh.
  const T* lines() const { return lines_.data(); }

  // The tangent point of the lower line for upper end u (the entry crossing_tangents_row reads);
  // past the table a point far enough left that its tangent is that constant line.
  T point_below(T u) const { return points_[entry(u)]; }
  static int entry(T u) {
    const T cell = (u > 0 ? u : T(0)) / kStep + 1;
    return static_cast<int>(cell < static_cast<T>(kPoints) ? cell : static_cast<T>(kPoints));
  }

 private:
  TanhTangentTable() : lines_(2 * (kPoints + 1)), points_(kPoints + 1) {
    // Whether the tangent at d stays under tanh up to u.
    auto under = [](double u, double d) {
      const double t = std::tanh(d);
      return (1 - t * t) * (u - d) + t <= std::tanh(u);
    };
    for (int i = 0; i < kPoints; ++i) {
      const double u = 0.01 * i;
      double lo = -1, hi = 0;
      while (!under(u, lo)) lo *= 2;
      for (int it = 0; it < 100; ++it) {
        const double mid = (lo + hi) / 2;
        (under(u, mid) ? lo : hi) = mid;
      }
      const double t = std::tanh(lo), slope = 1 - t * t;
      lines_[2 * i] = static_cast<T>(slope);
      lines_[2 * i + 1] = static_cast<T>(t - slope * lo);
      points_[i] = static_cast<T>(lo);
    }
    lines_[2 * kPoints] = 0;
    lines_[2 * kPoints + 1] = -1;
    points_[kPoints] = T(-1e4);
  }

  // Tabulated lines, so that the bounds pay no tanh for them.
  std::vector<T> lines_, points_;
};

// The crossing lines of tanh_lines_row for one row, packed like its output (read only where the
// interval crosses zero): below, the entry after u; above, by symmetry, slope s and bias -b of
// the entry after -l. Branch-free (gathers).
template <typename T>
void crossing_tangents_row(const T* __restrict table, const T* __restrict lo,
                           const T* __restrict hi, T* __restrict out, Index n) {
  using Table = TanhTangentTable<T>;
  for (Index j = 0; j < n; ++j) {
    const int below = Table::entry(hi[j]);
    const int above = Table::entry(-lo[j]);
    out[kLowerSlope * n + j] = table[2 * below];
    out[kLowerBias * n + j] = table[2 * below + 1];
    out[kUpperSlope * n + j] = table[2 * above];
    out[kUpperBias * n + j] = -table[2 * above + 1];
  }
}

// One row of n neurons of tanh_lines below: the lines packed into out (4n). Branch-free, with
// the conditions inline, so that GCC vectorizes it (it does not with bool temporaries, nor does
// Eigen 3.4's select on boolean masks). `cross` holds the tangent lines of neurons whose
// interval crosses zero (crossing_tangents), packed like out.
template <typename T>
void tanh_lines_row(const T* __restrict lo, const T* __restrict hi, const T* __restrict tl,
                    const T* __restrict tu, const T* __restrict tm, const T* __restrict cross,
                    T* __restrict out, Index n) {
  for (Index j = 0; j < n; ++j) {
    const T a = lo[j], b = hi[j], w = b - a;
    const T m = (a + b) * T(0.5), dm = 1 - tm[j] * tm[j], tangent_bias = tm[j] - dm * m;
    const T secant = (tu[j] - tl[j]) / (w >= kNarrow<T> ? w : T(1));
    const T secant_bias = tl[j] - secant * a;
    // Across zero the secant is sound below while it starts under the curve at l, above while
    // it ends over it at u; otherwise the precomputed tangents.
    const T dtl = 1 - tl[j] * tl[j], dtu = 1 - tu[j] * tu[j];
    const T cus = cross[kUpperSlope * n + j], cub = cross[kUpperBias * n + j];
    const T cls = cross[kLowerSlope * n + j], clb = cross[kLowerBias * n + j];
    const T cross_upper_slope = secant < dtu ? secant : cus;
    const T cross_upper_bias = secant < dtu ? secant_bias : cub;
    const T cross_lower_slope = secant < dtl ? secant : cls;
    const T cross_lower_bias = secant < dtl ? secant_bias : clb;
    const T upper_slope_else = (a < 0 && b > 0) ? cross_upper_slope : dm;
    const T upper_bias_else = (a < 0 && b > 0) ? cross_upper_bias : tangent_bias;
    const T lower_slope_else = (a < 0 && b > 0) ? cross_lower_slope : dm;
    const T lower_bias_else = (a < 0 && b > 0) ? cross_lower_bias : tangent_bias;
    out[kUpperSlope * n + j] =
        (w >= kNarrow<T> && b <= 0) ? secant : (w >= kNarrow<T> ? upper_slope_else : dm);
    out[kUpperBias * n + j] = (w >= kNarrow<T> && b <= 0)
                                  ? secant_bias
                                  : (w >= kNarrow<T> ? upper_bias_else : tangent_bias);
    out[kLowerSlope * n + j] =
        (w >= kNarrow<T> && a >= 0) ? secant : (w >= kNarrow<T> ? lower_slope_else : dm);
    out[kLowerBias * n + j] = (w >= kNarrow<T> && a >= 0)
                                  ? secant_bias
                                  : (w >= kNarrow<T> ? lower_bias_else : tangent_bias);
  }
}

// Its backward: g (4n) is the gradient of the packed lines; writes d/dl and d/du.
template <typename T>
void tanh_lines_row_backward(const T* __restrict lo, const T* __restrict hi, const T* __restrict tl,
                             const T* __restrict tu, const T* __restrict tm, const T* __restrict gr,
                             T* __restrict dl_out, T* __restrict du_out, Index n) {
  for (Index j = 0; j < n; ++j) {
    const T a = lo[j], b = hi[j], w = b - a;
    const T g_us = gr[kUpperSlope * n + j], g_ub = gr[kUpperBias * n + j];
    const T g_ls = gr[kLowerSlope * n + j], g_lb = gr[kLowerBias * n + j];
    // Tangent at the midpoint m = (l + u) / 2: d/dl = d/du = d/dm / 2.
    const T m = (a + b) * T(0.5), dm = 1 - tm[j] * tm[j];
    const T tangent_slope_d = -tm[j] * dm, tangent_bias_d = tm[j] * dm * m;
    const T tangent_upper = g_us * tangent_slope_d + g_ub * tangent_bias_d;
    const T tangent_lower = g_ls * tangent_slope_d + g_lb * tangent_bias_d;
    // Secant through (l, tanh l) and (u, tanh u).
    const T dtl = 1 - tl[j] * tl[j], dtu = 1 - tu[j] * tu[j];
    const T width = w >= kNarrow<T> ? w : T(1);
    const T secant = (tu[j] - tl[j]) / width;
    const T secant_dl = (secant - dtl) / width, secant_du = (dtu - secant) / width;
    const T secant_bias_dl = dtl - a * secant_dl - secant, secant_bias_du = -a * secant_du;
    // Across zero: the secant where it is sound, else a tangent at a point that is a step
    // function of l or u (a table), whose derivative is zero.
    const T secant_upper_dl = g_us * secant_dl + g_ub * secant_bias_dl;
    const T secant_upper_du = g_us * secant_du + g_ub * secant_bias_du;
    const T secant_lower_dl = g_ls * secant_dl + g_lb * secant_bias_dl;
    const T secant_lower_du = g_ls * secant_du + g_lb * secant_bias_du;
    const T cross_upper_dl = secant < dtu ? secant_upper_dl : T(0);
    const T cross_upper_du = secant < dtu ? secant_upper_du : T(0);
    const T cross_lower_dl = secant < dtl ? secant_lower_dl : T(0);
    const T cross_lower_du = secant < dtl ? secant_lower_du : T(0);
    const T upper_dl_else = (a < 0 && b > 0) ? cross_upper_dl : tangent_upper;
    const T upper_du_else = (a < 0 && b > 0) ? cross_upper_du : tangent_upper;
    const T lower_dl_else = (a < 0 && b > 0) ? cross_lower_dl : tangent_lower;
    const T lower_du_else = (a < 0 && b > 0) ? cross_lower_du : tangent_lower;
    const T upper_dl = (w >= kNarrow<T> && b <= 0)
                           ? secant_upper_dl
                           : (w >= kNarrow<T> ? upper_dl_else : tangent_upper);
    const T upper_du = (w >= kNarrow<T> && b <= 0)
                           ? secant_upper_du
                           : (w >= kNarrow<T> ? upper_du_else : tangent_upper);
    const T lower_dl = (w >= kNarrow<T> && a >= 0)
                           ? secant_lower_dl
                           : (w >= kNarrow<T> ? lower_dl_else : tangent_lower);
    const T lower_du = (w >= kNarrow<T> && a >= 0)
                           ? secant_lower_du
                           : (w >= kNarrow<T> ? lower_du_else : tangent_lower);
    dl_out[j] = upper_dl + lower_dl;
    du_out[j] = upper_du + lower_du;
  }
}

// The tanh relaxation as one tape operation with a hand-written backward: it runs on every
// layer of every CROWN pass, and as a composition of tape operations it cost more than the
// backward's matrix products. Cases: wide (u - l >= kNarrow) and convex (u <= 0), concave
// (l >= 0) or crossing zero; narrow intervals take the tangent both ways. Upper line: secant on
// convex pieces, tangent at the midpoint on concave ones, across zero the secant if it is sound
// else the tabulated tangent; the lower line mirrors it (bound_relaxations.md).
template <typename T>
Lines<T> tanh_lines(Var<T> l, Var<T> u) {
  const Index rows = l.value().rows(), n = l.value().cols();
  struct Tanh {
    Mat<T> l, u, m;  // tanh of the lower and upper ends and of the midpoint
  };
  auto th = std::make_shared<Tanh>();
  th->l = l.value().array().tanh();
  th->u = u.value().array().tanh();
  th->m = ((l.value() + u.value()) * T(0.5)).array().tanh();
  Mat<T> packed(rows, 4 * n);
  Eigen::Matrix<T, 1, Eigen::Dynamic> cross(4 * n);
  const T* table = TanhTangentTable<T>::instance().lines();
  for (Index i = 0; i < rows; ++i) {
    crossing_tangents_row(table, l.value().row(i).data(), u.value().row(i).data(), cross.data(), n);
    tanh_lines_row(l.value().row(i).data(), u.value().row(i).data(), th->l.row(i).data(),
                   th->u.row(i).data(), th->m.row(i).data(), cross.data(), packed.row(i).data(), n);
  }
  Var<T> out = l.tape->record(
      std::move(packed), {l, u}, [l, u, th, n](Tape<T>& tp, const Mat<T>& g, const Mat<T>&) {
        const Mat<T>& lv = tp.value(l);
        const Mat<T>& uv = tp.value(u);
        Mat<T> gl(lv.rows(), n), gu(lv.rows(), n);
        for (Index i = 0; i < lv.rows(); ++i) {
          tanh_lines_row_backward(lv.row(i).data(), uv.row(i).data(), th->l.row(i).data(),
                                  th->u.row(i).data(), th->m.row(i).data(), g.row(i).data(),
                                  gl.row(i).data(), gu.row(i).data(), n);
        }
        if (tp.requires_grad(l)) tp.accumulate(l, gl);
        if (tp.requires_grad(u)) tp.accumulate(u, gu);
      });
  return {out, n};
}

template <typename T>
Lines<T> activation_lines(Activation a, Var<T> l, Var<T> u) {
  if (a == Activation::kRelu) return relu_lines(l, u);
  if (a == Activation::kTanh) return tanh_lines(l, u);
  throw std::logic_error("bounds: no relaxation needed for the identity");
}

}  // namespace sa_rl::bounds::detail
