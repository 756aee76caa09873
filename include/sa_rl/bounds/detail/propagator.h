#pragma once

// The network as affine layers and the interval and linear (CROWN) passes over it, internal to
// src/bounds (bounds.cpp, alpha_crown.cpp); and the chunking of a batch without gradients.

#include <memory>
#include <optional>
#include <vector>

#include "sa_rl/bounds/detail/relaxations.h"

namespace sa_rl::bounds::detail {

using nn::BasicNetwork;
using nn::LayerType;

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

}  // namespace sa_rl::bounds::detail
