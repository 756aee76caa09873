#include "sa_rl/bounds/detail/alpha_crown.h"

#include <algorithm>
#include <vector>

#include "sa_rl/bounds/detail/propagator.h"
#include "sa_rl/nn/optimizer.h"

namespace sa_rl::bounds::detail {
namespace {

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

}  // namespace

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

template OutputBounds<float> alpha_crown_in_chunks<float>(Tape<float>&, const nn::BasicNetwork<float>&,
                                                          const InputBox<float>&,
                                                          const Specification<float>*,
                                                          const AlphaCrownOptions&, bool);
template OutputBounds<double> alpha_crown_in_chunks<double>(Tape<double>&,
                                                            const nn::BasicNetwork<double>&,
                                                            const InputBox<double>&,
                                                            const Specification<double>*,
                                                            const AlphaCrownOptions&, bool);

}  // namespace sa_rl::bounds::detail
