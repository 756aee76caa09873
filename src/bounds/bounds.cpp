#include "sa_rl/bounds/bounds.h"

#include <algorithm>
#include <stdexcept>

#include "sa_rl/common/error.h"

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
  }
  return "?";
}

Method method_from_string(const std::string& name) {
  if (name == "ibp") return Method::kIbp;
  if (name == "crown-ibp") return Method::kCrownIbp;
  if (name == "crown") return Method::kCrown;
  throw InputError("unknown bound method '" + name + "' (expected ibp, crown or crown-ibp)");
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
// per-neuron lines are per sample (batch x n). These run on the largest matrices of the method,
// so they avoid materializing repeated slopes and positive/negative parts.

// Backward of out = lambda * (lambda >= 0 ? pos : neg), elementwise (g: rows x n) or summed
// over each row (g: rows x 1). The two operations below share it.
template <typename T>
void relax_backward(Tape<T>& tp, Var<T> lambda, Var<T> pos, Var<T> neg, Index k, const Mat<T>& g) {
  const Mat<T>& l = tp.value(lambda);
  const Mat<T>& p = tp.value(pos);
  const Mat<T>& n = tp.value(neg);
  const bool summed = g.cols() == 1 && l.cols() != 1;
  const bool want_l = tp.requires_grad(lambda);
  Mat<T> gl = want_l ? Mat<T>(l.rows(), l.cols()) : Mat<T>();
  Mat<T> gp = Mat<T>::Zero(p.rows(), p.cols()), gn = Mat<T>::Zero(n.rows(), n.cols());
  Eigen::Array<T, 1, Eigen::Dynamic> gr(l.cols());
  for (Index r = 0; r < l.rows(); ++r) {
    const Index i = r / k;
    const auto lr = l.row(r).array();
    if (summed) {
      gr.setConstant(g(r, 0));
    } else {
      gr = g.row(r).array();
    }
    if (want_l) gl.row(r) = gr * (lr >= 0).select(p.row(i).array(), n.row(i).array());
    gp.row(i).array() += gr * lr.max(T(0));
    gn.row(i).array() += gr * lr.min(T(0));
  }
  if (want_l) tp.accumulate(lambda, gl);
  tp.accumulate(pos, gp);
  tp.accumulate(neg, gn);
}

// out(r, j) = lambda(r, j) * (lambda(r, j) >= 0 ? pos(r / K, j) : neg(r / K, j))
template <typename T>
Var<T> relax_lambda(Var<T> lambda, Var<T> pos, Var<T> neg, Index k) {
  const Mat<T>& lv = lambda.value();
  const Mat<T>& pv = pos.value();
  const Mat<T>& nv = neg.value();
  Mat<T> out(lv.rows(), lv.cols());
  for (Index r = 0; r < lv.rows(); ++r) {
    const auto l = lv.row(r).array();
    out.row(r) = l * (l >= 0).select(pv.row(r / k).array(), nv.row(r / k).array());
  }
  return lambda.tape->record(std::move(out), {lambda, pos, neg},
                             [lambda, pos, neg, k](Tape<T>& tp, const Mat<T>& g, const Mat<T>&) {
                               relax_backward(tp, lambda, pos, neg, k, g);
                             });
}

// out(r) = sum_j lambda(r, j) * (lambda(r, j) >= 0 ? pos(r / K, j) : neg(r / K, j))
template <typename T>
Var<T> relax_bias(Var<T> lambda, Var<T> pos, Var<T> neg, Index k) {
  const Mat<T>& lv = lambda.value();
  const Mat<T>& pv = pos.value();
  const Mat<T>& nv = neg.value();
  Mat<T> out(lv.rows(), 1);
  for (Index r = 0; r < lv.rows(); ++r) {
    const auto l = lv.row(r).array();
    out(r, 0) = (l * (l >= 0).select(pv.row(r / k).array(), nv.row(r / k).array())).sum();
  }
  return lambda.tape->record(std::move(out), {lambda, pos, neg},
                             [lambda, pos, neg, k](Tape<T>& tp, const Mat<T>& g, const Mat<T>&) {
                               relax_backward(tp, lambda, pos, neg, k, g);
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

// upper: a_u x + b_u >= act(x), lower: a_l x + b_l <= act(x) for x in [l, u] (batch x n each).
template <typename T>
struct Lines {
  Var<T> upper_slope, upper_bias, lower_slope, lower_bias;
};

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
  Lines<T> lines;
  lines.upper_slope = select(unstable, slope, t.constant(active));
  lines.upper_bias = select(unstable, -(slope * l), zero);
  lines.lower_slope = t.constant(active + adaptive);
  lines.lower_bias = zero;
  return lines;
}

template <typename T>
Lines<T> tanh_lines(Var<T> l, Var<T> u) {
  Tape<T>& t = *l.tape;
  const Mat<T>& lv = l.value();
  const Mat<T>& uv = u.value();
  // Intervals narrower than this use the tangent at the midpoint for both lines: the secant's
  // division would be all rounding, and the curvature error is below float resolution.
  const T kNarrow = T(1e-6);
  const Mat<T> narrow = ((uv - lv).array() < kNarrow).template cast<T>();
  const Mat<T> convex = (narrow.array() == 0 && uv.array() <= 0).template cast<T>();
  const Mat<T> concave = (narrow.array() == 0 && lv.array() >= 0).template cast<T>();
  const Mat<T> crossing =
      (narrow.array() == 0 && lv.array() < 0 && uv.array() > 0).template cast<T>();
  Var<T> one = t.constant(Mat<T>::Ones(lv.rows(), lv.cols()));
  Var<T> tl = tanh(l), tu = tanh(u);
  Var<T> m = (l + u) * T(0.5);
  Var<T> tm = tanh(m);
  Var<T> dm = 1.0 - square(tm);
  Var<T> tangent_bias = tm - dm * m;
  Var<T> width = select(narrow, one, u - l);
  Var<T> secant = (tu - tl) / width;
  Var<T> secant_bias = tl - secant * l;
  Var<T> k = minimum(1.0 - square(tl), 1.0 - square(tu));
  Lines<T> lines;
  // Upper: secant on convex pieces, tangent on concave (and narrow) ones, slope k through (u, tanh
  // u) across zero.
  lines.upper_slope = select(convex, secant, select(crossing, k, dm));
  lines.upper_bias = select(convex, secant_bias, select(crossing, tu - k * u, tangent_bias));
  lines.lower_slope = select(concave, secant, select(crossing, k, dm));
  lines.lower_bias = select(concave, secant_bias, select(crossing, tl - k * l, tangent_bias));
  return lines;
}

template <typename T>
Lines<T> activation_lines(Activation a, Var<T> l, Var<T> u) {
  if (a == Activation::kRelu) return relu_lines(l, u);
  if (a == Activation::kTanh) return tanh_lines(l, u);
  throw std::logic_error("bounds: no relaxation needed for the identity");
}

// ---- the network as affine layers -------------------------------------------------------------

template <typename T>
struct Affine {
  Var<T> w;      // out x in
  Var<T> b;      // 1 x out
  Var<T> b_col;  // out x 1
  Activation act;
};

template <typename T>
struct Interval {
  Var<T> lower, upper;
};

template <typename T>
class Propagator {
 public:
  Propagator(Tape<T>& tape, const BasicNetwork<T>& net, const InputBox<T>& box,
             std::vector<T>* grad)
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
      } else {
        a.w = nn::conv2d_matrix(param(wt, out_channels, fan_in), layer.conv);
        a.b = nn::repeat_cols(param(bt, 1, out_channels),
                              layer.conv.out_height() * layer.conv.out_width());
      }
      a.b_col = nn::reshape(a.b, a.b.cols(), 1);
      layers_.push_back(a);
    }
  }

  int num_layers() const { return static_cast<int>(layers_.size()); }

  // Pre-activation intervals of every layer by IBP, and the output interval.
  void run_ibp() {
    Var<T> c = center_, r = radius_;
    ibp_.clear();
    ibp_lines_.clear();
    for (int i = 0; i < num_layers(); ++i) {
      const Affine<T>& a = layers_[i];
      Var<T> cz = nn::linear(c, a.w, a.b);
      Var<T> rz = nn::linear(r, nn::abs(a.w), tape_.constant(Mat<T>::Zero(1, a.w.rows())));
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
      const Index n = layers_[j].w.rows();
      // Coefficients of z_j on h_{j-1}: W_j for every sample.
      Var<T> lambda = nn::tile_rows(layers_[j].w, batch_);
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
    Var<T> lower = relax_bias(c, ibp_output_.lower, ibp_output_.upper, k);
    Var<T> upper = relax_bias(c, ibp_output_.upper, ibp_output_.lower, k);
    return {nn::reshape(lower, batch_, k), nn::reshape(upper, batch_, k)};
  }

  // The output by a backward pass using `pre` as pre-activation intervals.
  OutputBounds<T> crown_output(const Specification<T>* spec, const std::vector<Interval<T>>& pre) {
    const int last = num_layers() - 1;
    const Index outputs = layers_[last].w.rows();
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
      lambda = nn::matmul(lambda, layers_[last].w);
      bounds[side] = nn::reshape(backward(last, lambda, bias, k, upper, pre), batch_, k);
    }
    return {bounds[0], bounds[1]};
  }

  const std::vector<Interval<T>>& ibp_intervals() const { return ibp_; }
  const std::vector<Interval<T>>& crown_intervals() const { return crown_; }

 private:
  Var<T> spec_matrix(const Specification<T>& spec) {
    const Index outputs = layers_.back().w.rows();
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

  // Passes the coefficients through activation i (pre-activation intervals pre[i]).
  void relax(int i, Var<T>& lambda, Var<T>& bias, Index k, bool upper,
             const std::vector<Interval<T>>& pre) {
    if (layers_[i].act == Activation::kIdentity) return;
    const Lines<T>& lines = lines_for(i, pre);
    // For an upper bound, positive coefficients take the upper line; for a lower bound, the
    // lower one.
    Var<T> pos_slope = upper ? lines.upper_slope : lines.lower_slope;
    Var<T> neg_slope = upper ? lines.lower_slope : lines.upper_slope;
    Var<T> pos_bias = upper ? lines.upper_bias : lines.lower_bias;
    Var<T> neg_bias = upper ? lines.lower_bias : lines.upper_bias;
    bias = bias + relax_bias(lambda, pos_bias, neg_bias, k);
    lambda = relax_lambda(lambda, pos_slope, neg_slope, k);
  }

  // lambda, bias: coefficients on h_{j-1} (the input of affine layer j). Goes down to the input
  // and concretizes over the box.
  Var<T> backward(int j, Var<T> lambda, Var<T> bias, Index k, bool upper,
                  const std::vector<Interval<T>>& pre) {
    for (int i = j - 1; i >= 0; --i) {
      relax(i, lambda, bias, k, upper, pre);
      bias = bias + nn::matmul(lambda, layers_[i].b_col);
      lambda = nn::matmul(lambda, layers_[i].w);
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
  }
  throw std::logic_error("bounds: unknown method");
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

}  // namespace

template <typename T>
OutputBounds<T> compute_bounds(Tape<T>& tape, const BasicNetwork<T>& net, const InputBox<T>& box,
                               Method method, const NonDeducedT<Specification<T>>* spec,
                               NonDeducedT<std::vector<T>>* grad) {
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
  if (inner == Method::kIbp)
    throw std::invalid_argument("mixed_bounds: inner must be crown or crown-ibp");
  return in_chunks(tape, box, spec,
                   [&](Tape<T>& t, const InputBox<T>& b, const Specification<T>* s) {
                     Propagator<T> p(t, net, b, grad);
                     const OutputBounds<T> ibp = p.ibp_output(s);
                     if (beta == 1) return ibp;
                     const OutputBounds<T> other = bounds_by(p, inner, s);
                     if (beta == 0) return other;
                     return OutputBounds<T>{ibp.lower * beta + other.lower * (T(1) - beta),
                                            ibp.upper * beta + other.upper * (T(1) - beta)};
                   });
}

#define SA_RL_INSTANTIATE_BOUNDS(T)                                                                \
  template InputBox<T> linf_box(const MatrixT<T>&, const std::vector<T>&,                          \
                                std::optional<std::pair<T, T>>);                                   \
  template InputBox<T> linf_box(const MatrixT<T>&, T, std::optional<std::pair<T, T>>);             \
  template OutputBounds<T> compute_bounds<T>(Tape<T>&, const BasicNetwork<T>&, const InputBox<T>&, \
                                             Method, const Specification<T>*, std::vector<T>*);    \
  template OutputBounds<T> mixed_bounds<T>(Tape<T>&, const BasicNetwork<T>&, const InputBox<T>&,   \
                                           T, Method, const Specification<T>*, std::vector<T>*);

SA_RL_INSTANTIATE_BOUNDS(float)
SA_RL_INSTANTIATE_BOUNDS(double)

}  // namespace sa_rl::bounds
