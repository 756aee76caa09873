#pragma once

// Reverse-mode automatic differentiation over Eigen matrices.
//
// Every value is a 2-D matrix: rows are the batch, columns the features (images are stored
// flattened channel-major, one sample per row). Operations record a closure on a Tape; backward()
// replays them in reverse. Layers, losses, distributions, attacks and bound propagation all build
// on these few operations instead of writing backward passes of their own.
//
// Scalar type: training and inference run in float; double is instantiated so that
// finite-difference tests can check every gradient tightly.

#include <Eigen/Core>
#include <deque>
#include <functional>
#include <vector>

#include "sa_rl/common/matrix.h"

namespace sa_rl::nn {

using sa_rl::Matrix;
using sa_rl::MatrixD;
using sa_rl::MatrixT;

template <typename T>
class Tape;

// A handle to a value on a tape. Cheap to copy; valid while its tape is not cleared.
template <typename T>
struct Var {
  using Scalar = T;
  Tape<T>* tape = nullptr;
  int id = -1;

  const MatrixT<T>& value() const { return tape->value(*this); }
  Eigen::Index rows() const { return value().rows(); }
  Eigen::Index cols() const { return value().cols(); }
};

template <typename T>
class Tape {
 public:
  using Mat = MatrixT<T>;
  // Called during backward with the gradient and the value of the node's output.
  using BackwardFn = std::function<void(Tape&, const Mat& grad_out, const Mat& value_out)>;

  // With record = false no closures are kept: inference pays only for the forward values.
  explicit Tape(bool record = true) : record_(record) {}

  Var<T> constant(Mat value);
  // A leaf whose gradient is read back with grad() (e.g. the observation under attack).
  Var<T> variable(Mat value);
  // A leaf over caller-owned data; its gradient is added into `grad` (same size) by backward().
  // `grad` may be null: the parameter is then treated as a constant.
  Var<T> parameter(const T* data, Eigen::Index rows, Eigen::Index cols, T* grad);

  const Mat& value(Var<T> v) const { return nodes_[v.id].value; }
  // Gradient of the last backward() output; an all-zero matrix if no path reached v.
  Mat grad(Var<T> v) const;
  bool requires_grad(Var<T> v) const { return nodes_[v.id].requires_grad; }
  bool recording() const { return record_; }

  // Back-propagates from a 1x1 output. May be called once per recorded graph.
  void backward(Var<T> output);
  void clear() { nodes_.clear(); }
  size_t size() const { return nodes_.size(); }

  // For operation implementations: records a result computed from `inputs`.
  Var<T> record(Mat value, std::initializer_list<Var<T>> inputs, BackwardFn backward);
  // The same for a number of inputs known only at run time (concat_rows).
  Var<T> record(Mat value, const std::vector<Var<T>>& inputs, BackwardFn backward);
  // Adds `g` to the block of node `v`'s gradient at (row, col) (allocating the gradient, zero,
  // on first use): a slice's backward, without a full-size zero matrix per slice.
  template <typename Derived>
  void accumulate_block(Var<T> v, Eigen::Index row, Eigen::Index col,
                        const Eigen::MatrixBase<Derived>& g) {
    Node& n = nodes_[v.id];
    if (!n.requires_grad) return;
    if (n.grad.size() == 0) n.grad = Mat::Zero(n.value.rows(), n.value.cols());
    n.grad.block(row, col, g.rows(), g.cols()) += g;
  }
  // Adds `g` to the gradient of node `v` (allocating it on first use).
  template <typename Derived>
  void accumulate(Var<T> v, const Eigen::MatrixBase<Derived>& g) {
    Node& n = nodes_[v.id];
    if (!n.requires_grad) return;
    if (n.grad.size() == 0) {
      // noalias: a product is computed in place; plain assignment would evaluate it into a
      // column-major temporary and transpose-copy it (a weight gradient's x^T g: ~30% of a
      // bound pass).
      n.grad.resize(g.rows(), g.cols());
      n.grad.noalias() = g;
    } else {
      n.grad += g;
    }
  }

 private:
  struct Node {
    Mat value;
    Mat grad;
    bool requires_grad = false;
    BackwardFn backward;
    T* external_grad = nullptr;
  };
  Var<T> push(Node node);
  // Both record()s: the inputs as a range, so that neither copies them.
  Var<T> record(Mat value, const Var<T>* first, const Var<T>* last, BackwardFn backward);

  bool record_;
  // A deque: values stay where they are while later operations append, so a reference from
  // value() remains valid for the tape's lifetime.
  std::deque<Node> nodes_;
};

// ---- operations -------------------------------------------------------------------------------
// Binary elementwise operations broadcast: an operand of one row (or one column, or 1x1) is
// repeated to the other's shape, and its gradient is summed back.

template <typename T>
Var<T> operator+(Var<T> a, Var<T> b);
template <typename T>
Var<T> operator-(Var<T> a, Var<T> b);
template <typename T>
Var<T> operator*(Var<T> a, Var<T> b);
template <typename T>
Var<T> operator/(Var<T> a, Var<T> b);
template <typename T>
Var<T> operator-(Var<T> a);
// Scalars are taken as Var<T>::Scalar (a non-deduced context), so `v * 0.5` works for float too.
template <typename T>
Var<T> operator+(Var<T> a, typename Var<T>::Scalar s);
template <typename T>
Var<T> operator*(Var<T> a, typename Var<T>::Scalar s);
template <typename T>
Var<T> operator+(typename Var<T>::Scalar s, Var<T> a) {
  return a + s;
}
template <typename T>
Var<T> operator-(Var<T> a, typename Var<T>::Scalar s) {
  return a + (-s);
}
template <typename T>
Var<T> operator-(typename Var<T>::Scalar s, Var<T> a) {
  return (-a) + s;
}
template <typename T>
Var<T> operator*(typename Var<T>::Scalar s, Var<T> a) {
  return a * s;
}

// a (n x k) times b (k x m).
template <typename T>
Var<T> matmul(Var<T> a, Var<T> b);
// x * w^T + bias: x is batch x in, w is out x in (row-major, as stored), bias is 1 x out.
template <typename T>
Var<T> linear(Var<T> x, Var<T> w, Var<T> bias);

template <typename T>
Var<T> tanh(Var<T> a);
template <typename T>
Var<T> relu(Var<T> a);
template <typename T>
Var<T> exp(Var<T> a);
template <typename T>
Var<T> log(Var<T> a);
template <typename T>
Var<T> square(Var<T> a);
template <typename T>
Var<T> abs(Var<T> a);
// Elementwise clamp; the gradient is zero where the value was clamped.
template <typename T>
Var<T> clamp(Var<T> a, typename Var<T>::Scalar lo, typename Var<T>::Scalar hi);
template <typename T>
Var<T> minimum(Var<T> a, Var<T> b);
template <typename T>
Var<T> maximum(Var<T> a, Var<T> b);
// Elementwise Huber function with threshold delta.
template <typename T>
Var<T> huber(Var<T> a, typename Var<T>::Scalar delta);

template <typename T>
Var<T> sum(Var<T> a);  // 1x1
template <typename T>
Var<T> mean(Var<T> a);  // 1x1
template <typename T>
Var<T> row_sum(Var<T> a);  // rows x 1
template <typename T>
Var<T> row_max(Var<T> a);  // rows x 1 (gradient to the first maximum)
// Row-wise log-softmax.
template <typename T>
Var<T> log_softmax(Var<T> a);
// out(i) = a(i, index[i]): rows x 1.
template <typename T>
Var<T> gather(Var<T> a, const std::vector<int>& index);
// [a b] side by side (same number of rows).
template <typename T>
Var<T> concat_cols(Var<T> a, Var<T> b);
// Columns [begin, begin + count).
template <typename T>
Var<T> slice_cols(Var<T> a, Eigen::Index begin, Eigen::Index count);
// Rows [begin, begin + count).
template <typename T>
Var<T> slice_rows(Var<T> a, Eigen::Index begin, Eigen::Index count);
// The parts stacked top to bottom (same number of columns; at least one part).
template <typename T>
Var<T> concat_rows(const std::vector<Var<T>>& parts);
// The same value, seen as a constant by backward().
template <typename T>
Var<T> stop_gradient(Var<T> a);
// The same row-major data seen as rows x cols.
template <typename T>
Var<T> reshape(Var<T> a, Eigen::Index rows, Eigen::Index cols);
// Each row repeated `times` times in place: r0 r0 r0 r1 r1 r1 ...
template <typename T>
Var<T> repeat_rows(Var<T> a, Eigen::Index times);
// The whole matrix stacked `times` times: r0 r1 r0 r1 ...
template <typename T>
Var<T> tile_rows(Var<T> a, Eigen::Index times);
// Each column repeated `times` times in place (e.g. a per-channel bias over the pixels).
template <typename T>
Var<T> repeat_cols(Var<T> a, Eigen::Index times);
// where(mask, a, b) elementwise; mask is a constant of the same shape (nonzero: take a).
template <typename T>
Var<T> select(const MatrixT<T>& mask, Var<T> a, Var<T> b);

struct Conv2dShape {
  int in_channels = 0, in_height = 0, in_width = 0;
  int out_channels = 0, kernel_height = 0, kernel_width = 0;
  int stride = 1, padding = 0;
  int out_height() const { return (in_height + 2 * padding - kernel_height) / stride + 1; }
  int out_width() const { return (in_width + 2 * padding - kernel_width) / stride + 1; }
  int in_size() const { return in_channels * in_height * in_width; }
  int out_size() const { return out_channels * out_height() * out_width(); }
  int patch_size() const { return in_channels * kernel_height * kernel_width; }
};

// One sample (C*H*W) unfolded into patches: row (c, ki, kj), column (oy, ox); and the adjoint,
// adding patch gradients back onto the sample's pixels (conv2d's and InputGradient's unfolding).
template <typename T>
void im2col(const T* x, const Conv2dShape& s, MatrixT<T>& col);
template <typename T>
void col2im_add(const MatrixT<T>& col, const Conv2dShape& s, T* dx);
// A conv layer's arithmetic on a batch, row by row, shared by conv2d, conv2d_transpose and the
// tape-free InputGradient so that they agree bit for bit: out (batch x out_size) = per sample
// W x patches + the channel's bias; and the input gradient gx (batch x in_size, overwritten) =
// per sample W^T x the output gradient, folded back onto the pixels. `col` is scratch.
template <typename T>
void conv2d_rows(const MatrixT<T>& x, Eigen::Ref<const MatrixT<T>> w,
                 Eigen::Ref<const MatrixT<T>> bias, const Conv2dShape& s, MatrixT<T>& out,
                 MatrixT<T>& col);
template <typename T>
void conv2d_input_gradient_rows(const MatrixT<T>& g, Eigen::Ref<const MatrixT<T>> w,
                                const Conv2dShape& s, MatrixT<T>& gx, MatrixT<T>& col);

// 2-D cross-correlation with zero padding. x: batch x (C*H*W); w: out_channels x (C*kh*kw),
// the row-major flattening of [out][in][kh][kw]; bias: 1 x out_channels. Output: batch x
// (out_channels*out_h*out_w), channel-major.
template <typename T>
Var<T> conv2d(Var<T> x, Var<T> w, Var<T> bias, const Conv2dShape& shape);
// The conv layer's weights as the equivalent dense matrix (out_size x in_size), so that bound
// propagation treats every layer as affine.
template <typename T>
Var<T> conv2d_matrix(Var<T> w, const Conv2dShape& shape);
// a x conv2d_matrix(w) without the dense matrix: rows of coefficients on a conv layer's output
// (batch x out_size) taken to its input (batch x in_size), as bound propagation's backward passes
// need them; ~patch/in_size of the dense product's work.
template <typename T>
Var<T> conv2d_transpose(Var<T> a, Var<T> w, const Conv2dShape& shape);

}  // namespace sa_rl::nn
