#include "sa_rl/bounds/bounds.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <vector>

#include "sa_rl/common/error.h"
#include "sa_rl/nn/optimizer.h"

namespace sa_rl::bounds {

using Eigen::Index;
using nn::Activation;
using nn::BasicNetwork;
using nn::LayerType;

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

namespace {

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

}  // namespace

LinearRelaxation tanh_relaxation(double l, double u) {
  if (!(l <= u)) throw std::invalid_argument("tanh_relaxation: needs l <= u");
  const double tl = std::tanh(l), tu = std::tanh(u), tm = std::tanh((l + u) / 2);
  double cross[4], out[4];
  crossing_tangents_row(TanhTangentTable<double>::instance().lines(), &l, &u, cross, 1);
  tanh_lines_row(&l, &u, &tl, &tu, &tm, cross, out, 1);
  return {out[kUpperSlope], out[kUpperBias], out[kLowerSlope], out[kLowerBias]};
}

namespace {

template <typename T>
Lines<T> activation_lines(Activation a, Var<T> l, Var<T> u) {
  if (a == Activation::kRelu) return relu_lines(l, u);
  if (a == Activation::kTanh) return tanh_lines(l, u);
  throw std::logic_error("bounds: no relaxation needed for the identity");
}

// ---- the network as affine layers -------------------------------------------------------------

template <typename T>
struct Affine {
  Var<T> w;      // out x in; for a conv layer built only if a pass needs it (see weight())
  Var<T> b;      // 1 x out
  Var<T> b_col;  // out x 1
  Activation act;
  Index out_size = 0;
  // Conv layers keep their kernel: IBP and the backward passes convolve instead of multiplying
  // by the dense equivalent (in_size / patch times less work: ~11x for MinAtar's first layer).
  std::optional<nn::Conv2dShape> conv;
  Var<T> kernel, kernel_bias;  // out_channels x patch, 1 x out_channels
};

template <typename T>
struct Interval {
  Var<T> lower, upper;
};

template <typename T>
class Propagator {
 public:
  // head_as_identity: the last layer's activation is left out (monotone_head_bounds).
  Propagator(Tape<T>& tape, const BasicNetwork<T>& net, const InputBox<T>& box,
             std::vector<T>* grad, bool head_as_identity = false)
      : tape_(tape), batch_(box.lower.rows()) {
    if (box.lower.cols() != net.input_size() || box.upper.rows() != box.lower.rows() ||
        box.upper.cols() != box.lower.cols()) {
      throw std::invalid_argument("bounds: the input box does not match the network's input");
    }
    if ((box.upper.array() < box.lower.array()).any()) {
      throw std::invalid_argument("bounds: input box with lower > upper");
    }
    if (grad != nullptr && grad->size() != net.layout().total) {
      throw std::invalid_argument("bounds: gradient buffer has the wrong size");
    }
    center_ = tape.constant((box.lower + box.upper) * T(0.5));
    radius_ = tape.constant((box.upper - box.lower) * T(0.5));
    size_t tensor = 0;
    for (const nn::LayerSpec& layer : net.layers()) {
      if (layer.type == LayerType::kFlatten) continue;
      const nn::ParameterTensor& wt = net.layout().tensors[tensor];
      const nn::ParameterTensor& bt = net.layout().tensors[tensor + 1];
      tensor += 2;
      auto param = [&](const nn::ParameterTensor& p, Index rows, Index cols) {
        return tape.parameter(net.parameters().data() + p.offset, rows, cols,
                              grad != nullptr ? grad->data() + p.offset : nullptr);
      };
      const Index out_channels = wt.shape[0];
      const Index fan_in = static_cast<Index>(wt.size) / out_channels;
      Affine<T> a;
      a.act = layer.activation;
      if (layer.type == LayerType::kDense) {
        a.w = param(wt, out_channels, fan_in);
        a.b = param(bt, 1, out_channels);
        a.out_size = out_channels;
      } else {
        a.conv = layer.conv;
        a.kernel = param(wt, out_channels, fan_in);
        a.kernel_bias = param(bt, 1, out_channels);
        a.b = nn::repeat_cols(a.kernel_bias, layer.conv.out_height() * layer.conv.out_width());
        a.out_size = layer.conv.out_size();
      }
      a.b_col = nn::reshape(a.b, a.b.cols(), 1);
      layers_.push_back(a);
    }
    if (head_as_identity && !layers_.empty()) layers_.back().act = Activation::kIdentity;
  }

  int num_layers() const { return static_cast<int>(layers_.size()); }

  // Pre-activation intervals of every layer by IBP, and the output interval.
  void run_ibp() {
    Var<T> c = center_, r = radius_;
    ibp_.clear();
    ibp_lines_.clear();
    for (int i = 0; i < num_layers(); ++i) {
      const Affine<T>& a = layers_[i];
      Var<T> cz, rz;
      if (a.conv) {
        cz = nn::conv2d(c, a.kernel, a.kernel_bias, *a.conv);
        rz = nn::conv2d(r, nn::abs(a.kernel), tape_.constant(Mat<T>::Zero(1, a.conv->out_channels)),
                        *a.conv);
      } else {
        cz = nn::linear(c, a.w, a.b);
        rz = nn::linear(r, nn::abs(a.w), tape_.constant(Mat<T>::Zero(1, a.out_size)));
      }
      Interval<T> z{cz - rz, cz + rz};
      ibp_.push_back(z);
      Var<T> lo = nn::activate(z.lower, a.act), hi = nn::activate(z.upper, a.act);
      if (i + 1 == num_layers()) {
        ibp_output_ = {lo, hi};
      } else {
        c = (lo + hi) * T(0.5);
        r = (hi - lo) * T(0.5);
      }
    }
  }

  // Pre-activation intervals by CROWN: the first layer's are exact (IBP of an affine map); each
  // later one is bounded by a backward pass over the layers below it.
  void run_crown_intermediate() {
    if (ibp_.empty()) run_ibp();
    crown_.assign(1, ibp_[0]);
    crown_lines_.clear();
    for (int j = 1; j < num_layers(); ++j) {
      const bool needed = layers_[j].act != Activation::kIdentity;
      if (!needed) {
        crown_.push_back(ibp_[j]);  // never read: no relaxation at this layer
        continue;
      }
      const Index n = layers_[j].out_size;
      // Coefficients of z_j on h_{j-1}: W_j for every sample.
      Var<T> lambda = nn::tile_rows(weight(j), batch_);
      Var<T> bias = nn::tile_rows(layers_[j].b_col, batch_);
      Var<T> upper = backward(j, lambda, bias, n, true, crown_);
      Var<T> lower = backward(j, lambda, bias, n, false, crown_);
      crown_.push_back({nn::reshape(lower, batch_, n), nn::reshape(upper, batch_, n)});
    }
  }

  OutputBounds<T> ibp_output(const Specification<T>* spec) {
    if (ibp_.empty()) run_ibp();
    if (spec == nullptr) return {ibp_output_.lower, ibp_output_.upper};
    Var<T> c = spec_matrix(*spec);
    const Index k = spec->rows_per_sample;
    // The output interval packed as [lower | upper]: parts 0 and 1.
    const Lines<T> interval{concat_cols(ibp_output_.lower, ibp_output_.upper),
                            ibp_output_.lower.cols()};
    Var<T> lower = relax_bias(c, interval, 0, 1, k);
    Var<T> upper = relax_bias(c, interval, 1, 0, k);
    return {nn::reshape(lower, batch_, k), nn::reshape(upper, batch_, k)};
  }

  // The output by a backward pass using `pre` as pre-activation intervals.
  OutputBounds<T> crown_output(const Specification<T>* spec, const std::vector<Interval<T>>& pre) {
    const int last = num_layers() - 1;
    const Index outputs = layers_[last].out_size;
    Var<T> c;
    Index k;
    if (spec == nullptr) {
      c = tape_.constant(Mat<T>::Identity(outputs, outputs).replicate(batch_, 1));
      k = outputs;
    } else {
      c = spec_matrix(*spec);
      k = spec->rows_per_sample;
    }
    Var<T> bounds[2];
    for (int side = 0; side < 2; ++side) {
      const bool upper = side == 1;
      Var<T> lambda = c;
      Var<T> bias = tape_.constant(Mat<T>::Zero(c.rows(), 1));
      relax(last, lambda, bias, k, upper, pre);
      bias = bias + nn::matmul(lambda, layers_[last].b_col);
      lambda = times_weight(last, lambda);
      bounds[side] = nn::reshape(backward(last, lambda, bias, k, upper, pre), batch_, k);
    }
    return {bounds[0], bounds[1]};
  }

  const std::vector<Interval<T>>& ibp_intervals() const { return ibp_; }
  const std::vector<Interval<T>>& crown_intervals() const { return crown_; }
  const Affine<T>& layer(int i) const { return layers_[i]; }
  Index batch() const { return batch_; }

  // CROWN's intermediate intervals computed elsewhere (on another tape), as constants here.
  void set_crown_intervals(const std::vector<std::pair<Mat<T>, Mat<T>>>& intervals) {
    crown_.clear();
    crown_lines_.clear();
    for (const auto& [lo, hi] : intervals)
      crown_.push_back({tape_.constant(lo), tape_.constant(hi)});
  }

  // The specification as coefficient rows (identity without one) and K, its rows per sample.
  std::pair<Var<T>, Index> output_coefficients(const Specification<T>* spec) {
    if (spec != nullptr) return {spec_matrix(*spec), spec->rows_per_sample};
    const Index outputs = layers_.back().out_size;
    return {tape_.constant(Mat<T>::Identity(outputs, outputs).replicate(batch_, 1)), outputs};
  }

  // One side of the output bound of C f by a backward pass whose relaxation of each activation
  // i is lines[i], one row per row of c (alpha-CROWN's per-output lines).
  Var<T> output_side_with_lines(Var<T> c, Index k, bool upper,
                                const std::vector<std::optional<Lines<T>>>& lines) {
    Var<T> lambda = c;
    Var<T> bias = tape_.constant(Mat<T>::Zero(c.rows(), 1));
    for (int i = num_layers() - 1; i >= 0; --i) {
      if (layers_[i].act != Activation::kIdentity) apply_lines(*lines[i], 1, lambda, bias, upper);
      bias = bias + nn::matmul(lambda, layers_[i].b_col);
      lambda = times_weight(i, lambda);
    }
    Var<T> at_center = row_dot_repeated(lambda, center_, k);
    Var<T> spread = row_dot_repeated(nn::abs(lambda), radius_, k);
    Var<T> side = upper ? at_center + spread + bias : at_center - spread + bias;
    return nn::reshape(side, batch_, k);
  }

 private:
  Var<T> spec_matrix(const Specification<T>& spec) {
    const Index outputs = layers_.back().out_size;
    if (spec.matrix.cols() != outputs || spec.rows_per_sample <= 0) {
      throw std::invalid_argument("bounds: specification has " +
                                  std::to_string(spec.matrix.cols()) + " columns for " +
                                  std::to_string(outputs) + " outputs");
    }
    if (spec.per_sample) {
      if (spec.matrix.rows() != batch_ * spec.rows_per_sample) {
        throw std::invalid_argument("bounds: per-sample specification needs batch * K rows");
      }
      return tape_.constant(spec.matrix);
    }
    return tape_.constant(spec.matrix.replicate(batch_, 1));
  }

  // Layer i's weight as a dense matrix (out x in), built once for a conv layer.
  Var<T> weight(int i) {
    Affine<T>& a = layers_[i];
    if (a.w.tape == nullptr) a.w = nn::conv2d_matrix(a.kernel, *a.conv);
    return a.w;
  }

  // Coefficients on layer i's output (rows x out) taken to its input: lambda W_i.
  Var<T> times_weight(int i, Var<T> lambda) {
    const Affine<T>& a = layers_[i];
    return a.conv ? nn::conv2d_transpose(lambda, a.kernel, *a.conv) : nn::matmul(lambda, a.w);
  }

  // Passes the coefficients through activation i (pre-activation intervals pre[i]).
  void relax(int i, Var<T>& lambda, Var<T>& bias, Index k, bool upper,
             const std::vector<Interval<T>>& pre) {
    if (layers_[i].act == Activation::kIdentity) return;
    apply_lines(lines_for(i, pre), k, lambda, bias, upper);
  }

  // lines: one row per `k` rows of lambda.
  static void apply_lines(const Lines<T>& lines, Index k, Var<T>& lambda, Var<T>& bias,
                          bool upper) {
    // For an upper bound, positive coefficients take the upper line; for a lower bound, the
    // lower one.
    const Index pos_slope = upper ? kUpperSlope : kLowerSlope;
    const Index neg_slope = upper ? kLowerSlope : kUpperSlope;
    const Index pos_bias = upper ? kUpperBias : kLowerBias;
    const Index neg_bias = upper ? kLowerBias : kUpperBias;
    bias = bias + relax_bias(lambda, lines, pos_bias, neg_bias, k);
    lambda = relax_lambda(lambda, lines, pos_slope, neg_slope, k);
  }

  // lambda, bias: coefficients on h_{j-1} (the input of affine layer j). Goes down to the input
  // and concretizes over the box.
  Var<T> backward(int j, Var<T> lambda, Var<T> bias, Index k, bool upper,
                  const std::vector<Interval<T>>& pre) {
    for (int i = j - 1; i >= 0; --i) {
      relax(i, lambda, bias, k, upper, pre);
      bias = bias + nn::matmul(lambda, layers_[i].b_col);
      lambda = times_weight(i, lambda);
    }
    Var<T> at_center = row_dot_repeated(lambda, center_, k);
    Var<T> spread = row_dot_repeated(nn::abs(lambda), radius_, k);
    return upper ? at_center + spread + bias : at_center - spread + bias;
  }

  // The relaxation of activation i for the interval set `pre`, computed once per layer and set
  // (every backward pass through layer i uses the same lines).
  const Lines<T>& lines_for(int i, const std::vector<Interval<T>>& pre) {
    auto& cache = &pre == &crown_ ? crown_lines_ : ibp_lines_;
    if (cache.size() != layers_.size()) cache.assign(layers_.size(), std::nullopt);
    if (!cache[i]) cache[i] = activation_lines(layers_[i].act, pre[i].lower, pre[i].upper);
    return *cache[i];
  }

  Tape<T>& tape_;
  Index batch_;
  std::vector<std::optional<Lines<T>>> ibp_lines_, crown_lines_;
  Var<T> center_, radius_;
  std::vector<Affine<T>> layers_;
  std::vector<Interval<T>> ibp_, crown_;
  Interval<T> ibp_output_;
};

template <typename T>
OutputBounds<T> bounds_by(Propagator<T>& p, Method method, const Specification<T>* spec) {
  switch (method) {
    case Method::kIbp:
      return p.ibp_output(spec);
    case Method::kCrownIbp:
      if (p.ibp_intervals().empty()) p.run_ibp();
      return p.crown_output(spec, p.ibp_intervals());
    case Method::kCrown:
      p.run_crown_intermediate();
      return p.crown_output(spec, p.crown_intervals());
    case Method::kAlphaCrown:
      break;  // alpha_crown: it needs a tape per iteration
  }
  throw std::logic_error("bounds: unknown method");
}

// ---- alpha-CROWN -------------------------------------------------------------------------------

// One relaxed layer's free parameters, one row per bounded quantity (batch * K rows).
template <typename T>
struct FreeLines {
  Activation act = Activation::kIdentity;
  Index n = 0;
  Mat<T> base;                    // CROWN's lines, packed
  Mat<T> lower_free, upper_free;  // 1 where that line is optimized
  size_t offset[2][2] = {};       // [side][line: 0 lower, 1 upper] into the parameter vector
};

template <typename T>
OutputBounds<T> alpha_crown(Tape<T>& tape, const BasicNetwork<T>& net, const InputBox<T>& box,
                            const Specification<T>* spec, const AlphaCrownOptions& options,
                            bool head_as_identity) {
  if (options.iterations < 0 || !(options.learning_rate > 0)) {
    throw std::invalid_argument("alpha-crown: iterations must be >= 0 and learning_rate > 0");
  }
  // CROWN first: its intermediate intervals are kept, its output bound is the first best.
  Tape<T> plain(false);
  Propagator<T> crown(plain, net, box, nullptr, head_as_identity);
  crown.run_crown_intermediate();
  const OutputBounds<T> start = crown.crown_output(spec, crown.crown_intervals());
  Mat<T> best[2] = {start.lower.value(), start.upper.value()};
  const Index k = best[0].cols(), rows = crown.batch() * k;
  std::vector<std::pair<Mat<T>, Mat<T>>> intervals;
  for (const Interval<T>& iv : crown.crown_intervals())
    intervals.emplace_back(iv.lower.value(), iv.upper.value());

  // The parameters: tanh tangent points of the lower and upper lines, ReLU lower slopes; per
  // side, since the lower and the upper bound want different lines. Started at CROWN's choice.
  std::vector<float> params, low, high;
  std::vector<std::optional<FreeLines<T>>> free(crown.num_layers());
  const TanhTangentTable<T>& table = TanhTangentTable<T>::instance();
  const float kFar = 1e4f;  // a tangent point this far out gives the constant line
  for (int i = 0; i < crown.num_layers(); ++i) {
    const Activation act = crown.layer(i).act;
    if (act == Activation::kIdentity) continue;
    const Index n = intervals[i].first.cols();
    Mat<T> lo(rows, n), hi(rows, n);
    for (Index r = 0; r < rows; ++r) {
      lo.row(r) = intervals[i].first.row(r / k);
      hi.row(r) = intervals[i].second.row(r / k);
    }
    FreeLines<T> f;
    f.act = act;
    f.n = n;
    f.base = activation_lines(act, plain.constant(lo), plain.constant(hi)).packed.value();
    f.lower_free = Mat<T>::Zero(rows, n);
    f.upper_free = Mat<T>::Zero(rows, n);
    std::vector<float> init[2], range_lo[2], range_hi[2];  // per line
    for (int line = 0; line < 2; ++line) {
      init[line].assign(rows * n, 0.0f);
      range_lo[line].assign(rows * n, 0.0f);
      range_hi[line].assign(rows * n, 0.0f);
    }
    for (Index r = 0; r < rows; ++r) {
      for (Index j = 0; j < n; ++j) {
        const T a = lo(r, j), b = hi(r, j);
        const size_t e = static_cast<size_t>(r * n + j);
        if (act == Activation::kRelu) {
          if (a < 0 && b > 0) {
            f.lower_free(r, j) = 1;
            init[0][e] = static_cast<float>(f.base(r, kLowerSlope * n + j));
            range_hi[0][e] = 1;
          }
          continue;
        }
        if (!(b - a >= kNarrow<T>)) continue;
        const T tl = std::tanh(a), tu = std::tanh(b), secant = (tu - tl) / (b - a);
        const bool crossing = a < 0 && b > 0;
        if (b <= 0 || (crossing && !(secant < 1 - tl * tl))) {
          f.lower_free(r, j) = 1;
          const T d = table.point_below(b);
          init[0][e] = static_cast<float>(b <= 0 ? (a + b) / 2 : d);
          range_lo[0][e] = b <= 0 ? static_cast<float>(a) : -kFar;
          range_hi[0][e] = static_cast<float>(b <= 0 ? b : d);
        }
        if (a >= 0 || (crossing && !(secant < 1 - tu * tu))) {
          f.upper_free(r, j) = 1;
          const T d = -table.point_below(-a);
          init[1][e] = static_cast<float>(a >= 0 ? (a + b) / 2 : d);
          range_lo[1][e] = static_cast<float>(a >= 0 ? a : d);
          range_hi[1][e] = a >= 0 ? static_cast<float>(b) : kFar;
        }
      }
    }
    const int lines = act == Activation::kRelu ? 1 : 2;
    for (int side = 0; side < 2; ++side) {
      for (int line = 0; line < lines; ++line) {
        f.offset[side][line] = params.size();
        params.insert(params.end(), init[line].begin(), init[line].end());
        low.insert(low.end(), range_lo[line].begin(), range_lo[line].end());
        high.insert(high.end(), range_hi[line].begin(), range_hi[line].end());
      }
    }
    free[i] = std::move(f);
  }
  if (params.empty() || options.iterations == 0) {
    return {tape.constant(std::move(best[0])), tape.constant(std::move(best[1]))};
  }

  nn::AdamOptions adam_options;
  adam_options.learning_rate = static_cast<float>(options.learning_rate);
  nn::Adam adam(params.size(), adam_options);
  std::vector<float> grads(params.size());
  for (int it = 0;; ++it) {
    Tape<T> t(true);
    Propagator<T> p(t, net, box, nullptr, head_as_identity);
    p.set_crown_intervals(intervals);
    const auto [c, kk] = p.output_coefficients(spec);
    std::vector<std::pair<size_t, Var<T>>> blocks;
    auto block = [&](size_t offset, Index n) {
      Mat<T> m(rows, n);
      for (Index e = 0; e < m.size(); ++e) m.data()[e] = static_cast<T>(params[offset + e]);
      Var<T> v = t.variable(std::move(m));
      blocks.emplace_back(offset, v);
      return v;
    };
    Var<T> sides[2];
    for (int side = 0; side < 2; ++side) {
      std::vector<std::optional<Lines<T>>> lines(p.num_layers());
      for (int i = 0; i < p.num_layers(); ++i) {
        if (!free[i]) continue;
        const FreeLines<T>& f = *free[i];
        const Index n = f.n;
        auto part = [&](Index which) { return t.constant(f.base.middleCols(which * n, n)); };
        if (f.act == Activation::kRelu) {
          lines[i] = pack(part(kUpperSlope), part(kUpperBias),
                          select(f.lower_free, block(f.offset[side][0], n), part(kLowerSlope)),
                          part(kLowerBias));
          continue;
        }
        // The tangent at x: slope tanh'(x), through (x, tanh x).
        auto tangent = [](Var<T> x) {
          Var<T> th = nn::tanh(x);
          Var<T> slope = T(1) - th * th;
          return std::make_pair(slope, th - slope * x);
        };
        const auto [ls, lb] = tangent(block(f.offset[side][0], n));
        const auto [us, ub] = tangent(block(f.offset[side][1], n));
        lines[i] = pack(select(f.upper_free, us, part(kUpperSlope)),
                        select(f.upper_free, ub, part(kUpperBias)),
                        select(f.lower_free, ls, part(kLowerSlope)),
                        select(f.lower_free, lb, part(kLowerBias)));
      }
      sides[side] = p.output_side_with_lines(c, kk, side == 1, lines);
    }
    best[0] = best[0].cwiseMax(sides[0].value());
    best[1] = best[1].cwiseMin(sides[1].value());
    if (it == options.iterations) break;
    t.backward(sum(sides[1]) - sum(sides[0]));
    std::fill(grads.begin(), grads.end(), 0.0f);
    for (const auto& [offset, v] : blocks) {
      const Mat<T>& g = t.grad(v);
      for (Index e = 0; e < g.size(); ++e) grads[offset + e] += static_cast<float>(g.data()[e]);
    }
    adam.step(params, grads);
    for (size_t e = 0; e < params.size(); ++e) params[e] = std::clamp(params[e], low[e], high[e]);
  }
  return {tape.constant(std::move(best[0])), tape.constant(std::move(best[1]))};
}

// Without gradients, samples are independent: bound them in chunks, each on a tape of its own,
// so that CROWN's (samples x neurons) x neurons coefficient matrices stay in cache instead of
// growing to hundreds of megabytes (2048 Hopper states: 520 ms in one piece).
constexpr Index kChunk = 64;

template <typename T, typename Fn>
OutputBounds<T> in_chunks(Tape<T>& tape, const InputBox<T>& box, const Specification<T>* spec,
                          Fn bound) {
  const Index n = box.lower.rows();
  if (tape.recording() || n <= kChunk) return bound(tape, box, spec);
  MatrixT<T> lower, upper;
  for (Index begin = 0; begin < n; begin += kChunk) {
    const Index rows = std::min(kChunk, n - begin);
    const InputBox<T> part{box.lower.middleRows(begin, rows), box.upper.middleRows(begin, rows)};
    std::optional<Specification<T>> part_spec;
    if (spec != nullptr) {
      part_spec = *spec;
      if (spec->per_sample) {
        part_spec->matrix =
            spec->matrix.middleRows(begin * spec->rows_per_sample, rows * spec->rows_per_sample);
      }
    }
    Tape<T> local(false);
    const OutputBounds<T> b = bound(local, part, part_spec ? &*part_spec : nullptr);
    if (begin == 0) {
      lower.resize(n, b.lower.cols());
      upper.resize(n, b.upper.cols());
    }
    lower.middleRows(begin, rows) = b.lower.value();
    upper.middleRows(begin, rows) = b.upper.value();
  }
  return {tape.constant(std::move(lower)), tape.constant(std::move(upper))};
}

// alpha-CROWN in chunks (it records its own tapes per iteration), the result as constants on
// `tape`.
template <typename T>
OutputBounds<T> alpha_crown_in_chunks(Tape<T>& tape, const BasicNetwork<T>& net,
                                      const InputBox<T>& box, const Specification<T>* spec,
                                      const AlphaCrownOptions& options, bool head_as_identity) {
  Tape<T> untaped(false);
  const OutputBounds<T> b = in_chunks(
      untaped, box, spec, [&](Tape<T>& t, const InputBox<T>& part, const Specification<T>* s) {
        return alpha_crown(t, net, part, s, options, head_as_identity);
      });
  return {tape.constant(b.lower.value()), tape.constant(b.upper.value())};
}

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
