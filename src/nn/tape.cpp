#include "sa_rl/nn/tape.h"

#include <malloc.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace sa_rl::nn {

using Eigen::Index;

namespace {
// Tape values are large, short-lived matrices. glibc serves blocks above 128 KiB from fresh mmap
// pages and unmaps them on free, so every pass paid page faults: forward+backward of the Hopper
// policy at batch 2048 took 7.3 ms instead of 1.2 ms (bench_nn). Keeping such blocks in the heap
// lets the next pass reuse them.
const bool kAllocatorTuned = [] {
  mallopt(M_MMAP_THRESHOLD, 64 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  mallopt(M_TOP_PAD, 16 << 20);
  return true;
}();
}  // namespace

template <typename T>
Var<T> Tape<T>::push(Node node) {
  nodes_.push_back(std::move(node));
  return Var<T>{this, static_cast<int>(nodes_.size()) - 1};
}

template <typename T>
Var<T> Tape<T>::constant(Mat value) {
  Node n;
  n.value = std::move(value);
  return push(std::move(n));
}

template <typename T>
Var<T> Tape<T>::variable(Mat value) {
  Node n;
  n.value = std::move(value);
  n.requires_grad = record_;
  return push(std::move(n));
}

template <typename T>
Var<T> Tape<T>::parameter(const T* data, Index rows, Index cols, T* grad) {
  Node n;
  n.value = Eigen::Map<const Mat>(data, rows, cols);
  n.requires_grad = record_ && grad != nullptr;
  n.external_grad = n.requires_grad ? grad : nullptr;
  return push(std::move(n));
}

template <typename T>
typename Tape<T>::Mat Tape<T>::grad(Var<T> v) const {
  const Node& n = nodes_[v.id];
  if (n.grad.size() == 0) return Mat::Zero(n.value.rows(), n.value.cols());
  return n.grad;
}

template <typename T>
Var<T> Tape<T>::record(Mat value, const Var<T>* first, const Var<T>* last, BackwardFn backward) {
  Node n;
  n.value = std::move(value);
  if (record_) {
    for (const Var<T>* in = first; in != last; ++in) {
      if (in->tape != this) throw std::invalid_argument("tape: operands belong to different tapes");
      n.requires_grad = n.requires_grad || nodes_[in->id].requires_grad;
    }
  }
  if (n.requires_grad) n.backward = std::move(backward);
  return push(std::move(n));
}

template <typename T>
Var<T> Tape<T>::record(Mat value, std::initializer_list<Var<T>> inputs, BackwardFn backward) {
  return record(std::move(value), inputs.begin(), inputs.end(), std::move(backward));
}

template <typename T>
Var<T> Tape<T>::record(Mat value, const std::vector<Var<T>>& inputs, BackwardFn backward) {
  return record(std::move(value), inputs.data(), inputs.data() + inputs.size(), std::move(backward));
}

template <typename T>
void Tape<T>::backward(Var<T> output) {
  if (!record_) throw std::logic_error("tape: backward() on a tape that does not record");
  Node& out = nodes_[output.id];
  if (out.value.rows() != 1 || out.value.cols() != 1) {
    throw std::invalid_argument("tape: backward() needs a 1x1 output, got " +
                                std::to_string(out.value.rows()) + "x" +
                                std::to_string(out.value.cols()));
  }
  for (Node& n : nodes_) n.grad.resize(0, 0);
  if (!out.requires_grad) return;
  out.grad = Mat::Ones(1, 1);
  for (int i = output.id; i >= 0; --i) {
    Node& n = nodes_[i];
    if (!n.requires_grad || n.grad.size() == 0) continue;
    if (n.backward) n.backward(*this, n.grad, n.value);
    if (n.external_grad != nullptr) {
      Eigen::Map<Mat>(n.external_grad, n.value.rows(), n.value.cols()) += n.grad;
    }
  }
}

namespace {

template <typename T>
using Mat = MatrixT<T>;

Index broadcast_dim(Index x, Index y, const char* op) {
  if (x == y || y == 1) return x;
  if (x == 1) return y;
  throw std::invalid_argument(std::string("tape: cannot broadcast operands of ") + op + " (" +
                              std::to_string(x) + " vs " + std::to_string(y) + ")");
}

// Returns m repeated to r x c, using `storage` only when a copy is needed.
template <typename T>
const Mat<T>& expand(const Mat<T>& m, Index r, Index c, Mat<T>& storage) {
  if (m.rows() == r && m.cols() == c) return m;
  storage = m.replicate(r / m.rows(), c / m.cols());
  return storage;
}

// Adds gradient g (of the broadcast shape) to v, summing over the repeated dimensions.
template <typename T>
void accumulate_reduced(Tape<T>& t, Var<T> v, const Mat<T>& g) {
  if (!t.requires_grad(v)) return;
  const Index r = t.value(v).rows(), c = t.value(v).cols();
  if (g.rows() == r && g.cols() == c) {
    t.accumulate(v, g);
  } else if (r == 1 && c == 1) {
    t.accumulate(v, Mat<T>::Constant(1, 1, g.sum()));
  } else if (r == 1) {
    t.accumulate(v, g.colwise().sum());
  } else {
    t.accumulate(v, g.rowwise().sum());
  }
}

// Applies an elementwise binary function after broadcasting; `grad` maps (g, A, B) to the
// gradients of A and B in the broadcast shape.
template <typename T, typename Fwd, typename Bwd>
Var<T> binary(Var<T> a, Var<T> b, const char* name, Fwd fwd, Bwd grad) {
  Tape<T>& t = *a.tape;
  const Mat<T>& av = a.value();
  const Mat<T>& bv = b.value();
  const Index r = broadcast_dim(av.rows(), bv.rows(), name);
  const Index c = broadcast_dim(av.cols(), bv.cols(), name);
  Mat<T> sa, sb;
  Mat<T> out = fwd(expand(av, r, c, sa), expand(bv, r, c, sb));
  return t.record(std::move(out), {a, b},
                  [a, b, grad](Tape<T>& tp, const Mat<T>& g, const Mat<T>&) {
                    Mat<T> sa2, sb2;
                    const Mat<T>& ea = expand(tp.value(a), g.rows(), g.cols(), sa2);
                    const Mat<T>& eb = expand(tp.value(b), g.rows(), g.cols(), sb2);
                    Mat<T> ga, gb;
                    grad(g, ea, eb, tp.requires_grad(a), tp.requires_grad(b), ga, gb);
                    if (tp.requires_grad(a)) accumulate_reduced(tp, a, ga);
                    if (tp.requires_grad(b)) accumulate_reduced(tp, b, gb);
                  });
}

// Elementwise unary function; `grad` maps (g, a, y) to the gradient of a.
template <typename T, typename Fwd, typename Bwd>
Var<T> unary(Var<T> a, Fwd fwd, Bwd grad) {
  Tape<T>& t = *a.tape;
  Mat<T> out = fwd(a.value());
  return t.record(std::move(out), {a}, [a, grad](Tape<T>& tp, const Mat<T>& g, const Mat<T>& y) {
    tp.accumulate(a, grad(g, tp.value(a), y));
  });
}

}  // namespace

template <typename T>
Var<T> operator+(Var<T> a, Var<T> b) {
  return binary(
      a, b, "+", [](const Mat<T>& x, const Mat<T>& y) -> Mat<T> { return x + y; },
      [](const Mat<T>& g, const Mat<T>&, const Mat<T>&, bool, bool, Mat<T>& ga, Mat<T>& gb) {
        ga = g;
        gb = g;
      });
}

template <typename T>
Var<T> operator-(Var<T> a, Var<T> b) {
  return binary(
      a, b, "-", [](const Mat<T>& x, const Mat<T>& y) -> Mat<T> { return x - y; },
      [](const Mat<T>& g, const Mat<T>&, const Mat<T>&, bool, bool wb, Mat<T>& ga, Mat<T>& gb) {
        ga = g;
        if (wb) gb = -g;
      });
}

template <typename T>
Var<T> operator*(Var<T> a, Var<T> b) {
  return binary(
      a, b, "*", [](const Mat<T>& x, const Mat<T>& y) -> Mat<T> { return x.cwiseProduct(y); },
      [](const Mat<T>& g, const Mat<T>& x, const Mat<T>& y, bool wa, bool wb, Mat<T>& ga,
         Mat<T>& gb) {
        if (wa) ga = g.cwiseProduct(y);
        if (wb) gb = g.cwiseProduct(x);
      });
}

template <typename T>
Var<T> operator/(Var<T> a, Var<T> b) {
  return binary(
      a, b, "/", [](const Mat<T>& x, const Mat<T>& y) -> Mat<T> { return x.cwiseQuotient(y); },
      [](const Mat<T>& g, const Mat<T>& x, const Mat<T>& y, bool wa, bool wb, Mat<T>& ga,
         Mat<T>& gb) {
        if (wa) ga = g.cwiseQuotient(y);
        if (wb) gb = -(g.cwiseProduct(x).cwiseQuotient(y.cwiseProduct(y)));
      });
}

template <typename T>
Var<T> operator-(Var<T> a) {
  return unary(
      a, [](const Mat<T>& x) -> Mat<T> { return -x; },
      [](const Mat<T>& g, const Mat<T>&, const Mat<T>&) -> Mat<T> { return -g; });
}

template <typename T>
Var<T> operator+(Var<T> a, typename Var<T>::Scalar s) {
  return unary(
      a, [s](const Mat<T>& x) -> Mat<T> { return x.array() + s; },
      [](const Mat<T>& g, const Mat<T>&, const Mat<T>&) -> Mat<T> { return g; });
}

template <typename T>
Var<T> operator*(Var<T> a, typename Var<T>::Scalar s) {
  return unary(
      a, [s](const Mat<T>& x) -> Mat<T> { return x * s; },
      [s](const Mat<T>& g, const Mat<T>&, const Mat<T>&) -> Mat<T> { return g * s; });
}

template <typename T>
Var<T> matmul(Var<T> a, Var<T> b) {
  Tape<T>& t = *a.tape;
  if (a.cols() != b.rows()) throw std::invalid_argument("matmul: inner dimensions differ");
  Mat<T> out = a.value() * b.value();
  return t.record(std::move(out), {a, b}, [a, b](Tape<T>& tp, const Mat<T>& g, const Mat<T>&) {
    if (tp.requires_grad(a)) tp.accumulate(a, g * tp.value(b).transpose());
    if (tp.requires_grad(b)) tp.accumulate(b, tp.value(a).transpose() * g);
  });
}

template <typename T>
Var<T> linear(Var<T> x, Var<T> w, Var<T> bias) {
  Tape<T>& t = *x.tape;
  const Mat<T>& xv = x.value();
  const Mat<T>& wv = w.value();
  if (xv.cols() != wv.cols() || bias.rows() != 1 || bias.cols() != wv.rows()) {
    throw std::invalid_argument("linear: input has " + std::to_string(xv.cols()) +
                                " columns, weight is " + std::to_string(wv.rows()) + "x" +
                                std::to_string(wv.cols()));
  }
  Mat<T> out(xv.rows(), wv.rows());
  out.noalias() = xv * wv.transpose();
  out.rowwise() += bias.value().row(0);
  return t.record(std::move(out), {x, w, bias},
                  [x, w, bias](Tape<T>& tp, const Mat<T>& g, const Mat<T>&) {
                    if (tp.requires_grad(x)) tp.accumulate(x, g * tp.value(w));
                    if (tp.requires_grad(w)) tp.accumulate(w, g.transpose() * tp.value(x));
                    if (tp.requires_grad(bias)) tp.accumulate(bias, g.colwise().sum());
                  });
}

template <typename T>
Var<T> tanh(Var<T> a) {
  return unary(
      a, [](const Mat<T>& x) -> Mat<T> { return x.array().tanh(); },
      [](const Mat<T>& g, const Mat<T>&, const Mat<T>& y) -> Mat<T> {
        return g.array() * (T(1) - y.array().square());
      });
}

template <typename T>
Var<T> relu(Var<T> a) {
  return unary(
      a, [](const Mat<T>& x) -> Mat<T> { return x.cwiseMax(T(0)); },
      [](const Mat<T>& g, const Mat<T>& x, const Mat<T>&) -> Mat<T> {
        return (x.array() > T(0)).select(g, T(0));
      });
}

template <typename T>
Var<T> exp(Var<T> a) {
  return unary(
      a, [](const Mat<T>& x) -> Mat<T> { return x.array().exp(); },
      [](const Mat<T>& g, const Mat<T>&, const Mat<T>& y) -> Mat<T> { return g.cwiseProduct(y); });
}

template <typename T>
Var<T> log(Var<T> a) {
  return unary(
      a, [](const Mat<T>& x) -> Mat<T> { return x.array().log(); },
      [](const Mat<T>& g, const Mat<T>& x, const Mat<T>&) -> Mat<T> { return g.cwiseQuotient(x); });
}

template <typename T>
Var<T> square(Var<T> a) {
  return unary(
      a, [](const Mat<T>& x) -> Mat<T> { return x.array().square(); },
      [](const Mat<T>& g, const Mat<T>& x, const Mat<T>&) -> Mat<T> {
        return T(2) * g.cwiseProduct(x);
      });
}

template <typename T>
Var<T> abs(Var<T> a) {
  return unary(
      a, [](const Mat<T>& x) -> Mat<T> { return x.cwiseAbs(); },
      [](const Mat<T>& g, const Mat<T>& x, const Mat<T>&) -> Mat<T> {
        return g.array() * x.array().sign();
      });
}

template <typename T>
Var<T> clamp(Var<T> a, typename Var<T>::Scalar lo, typename Var<T>::Scalar hi) {
  return unary(
      a, [lo, hi](const Mat<T>& x) -> Mat<T> { return x.cwiseMax(lo).cwiseMin(hi); },
      [lo, hi](const Mat<T>& g, const Mat<T>& x, const Mat<T>&) -> Mat<T> {
        return (x.array() >= lo && x.array() <= hi).select(g, T(0));
      });
}

template <typename T>
Var<T> minimum(Var<T> a, Var<T> b) {
  return binary(
      a, b, "minimum", [](const Mat<T>& x, const Mat<T>& y) -> Mat<T> { return x.cwiseMin(y); },
      [](const Mat<T>& g, const Mat<T>& x, const Mat<T>& y, bool, bool, Mat<T>& ga, Mat<T>& gb) {
        ga = (x.array() <= y.array()).select(g, T(0));
        gb = (x.array() <= y.array()).select(T(0), g);
      });
}

template <typename T>
Var<T> maximum(Var<T> a, Var<T> b) {
  return binary(
      a, b, "maximum", [](const Mat<T>& x, const Mat<T>& y) -> Mat<T> { return x.cwiseMax(y); },
      [](const Mat<T>& g, const Mat<T>& x, const Mat<T>& y, bool, bool, Mat<T>& ga, Mat<T>& gb) {
        ga = (x.array() >= y.array()).select(g, T(0));
        gb = (x.array() >= y.array()).select(T(0), g);
      });
}

template <typename T>
Var<T> huber(Var<T> a, typename Var<T>::Scalar delta) {
  return unary(
      a,
      [delta](const Mat<T>& x) -> Mat<T> {
        const auto ax = x.array().abs();
        return (ax <= delta).select(T(0.5) * ax.square(), delta * (ax - T(0.5) * delta));
      },
      [delta](const Mat<T>& g, const Mat<T>& x, const Mat<T>&) -> Mat<T> {
        return g.array() * x.array().cwiseMax(-delta).cwiseMin(delta);
      });
}

template <typename T>
Var<T> sum(Var<T> a) {
  Mat<T> out(1, 1);
  out(0, 0) = a.value().sum();
  return a.tape->record(std::move(out), {a}, [a](Tape<T>& tp, const Mat<T>& g, const Mat<T>&) {
    const Mat<T>& av = tp.value(a);
    tp.accumulate(a, Mat<T>::Constant(av.rows(), av.cols(), g(0, 0)));
  });
}

template <typename T>
Var<T> mean(Var<T> a) {
  const T n = static_cast<T>(a.value().size());
  return sum(a) * (T(1) / n);
}

template <typename T>
Var<T> row_sum(Var<T> a) {
  Mat<T> out = a.value().rowwise().sum();
  return a.tape->record(std::move(out), {a}, [a](Tape<T>& tp, const Mat<T>& g, const Mat<T>&) {
    tp.accumulate(a, g.replicate(1, tp.value(a).cols()));
  });
}

template <typename T>
Var<T> row_max(Var<T> a) {
  const Mat<T>& av = a.value();
  Mat<T> out(av.rows(), 1);
  std::vector<Index> arg(av.rows());
  for (Index i = 0; i < av.rows(); ++i) out(i, 0) = av.row(i).maxCoeff(&arg[i]);
  return a.tape->record(std::move(out), {a}, [a, arg](Tape<T>& tp, const Mat<T>& g, const Mat<T>&) {
    const Mat<T>& v = tp.value(a);
    Mat<T> ga = Mat<T>::Zero(v.rows(), v.cols());
    for (Index i = 0; i < v.rows(); ++i) ga(i, arg[i]) = g(i, 0);
    tp.accumulate(a, ga);
  });
}

template <typename T>
Var<T> log_softmax(Var<T> a) {
  const Mat<T>& av = a.value();
  Mat<T> out(av.rows(), av.cols());
  for (Index i = 0; i < av.rows(); ++i) {
    const T m = av.row(i).maxCoeff();
    const T lse = m + std::log((av.row(i).array() - m).exp().sum());
    out.row(i) = av.row(i).array() - lse;
  }
  return a.tape->record(std::move(out), {a}, [a](Tape<T>& tp, const Mat<T>& g, const Mat<T>& y) {
    const Mat<T> p = y.array().exp();
    Mat<T> ga = g;
    ga -= (p.array().colwise() * g.rowwise().sum().array()).matrix();
    tp.accumulate(a, ga);
  });
}

template <typename T>
Var<T> gather(Var<T> a, const std::vector<int>& index) {
  const Mat<T>& av = a.value();
  if (static_cast<Index>(index.size()) != av.rows()) {
    throw std::invalid_argument("gather: " + std::to_string(index.size()) + " indices for " +
                                std::to_string(av.rows()) + " rows");
  }
  Mat<T> out(av.rows(), 1);
  for (Index i = 0; i < av.rows(); ++i) {
    if (index[i] < 0 || index[i] >= av.cols()) {
      throw std::invalid_argument("gather: index " + std::to_string(index[i]) + " out of range");
    }
    out(i, 0) = av(i, index[i]);
  }
  return a.tape->record(std::move(out), {a},
                        [a, index](Tape<T>& tp, const Mat<T>& g, const Mat<T>&) {
                          const Mat<T>& v = tp.value(a);
                          Mat<T> ga = Mat<T>::Zero(v.rows(), v.cols());
                          for (Index i = 0; i < v.rows(); ++i) ga(i, index[i]) = g(i, 0);
                          tp.accumulate(a, ga);
                        });
}

template <typename T>
Var<T> concat_cols(Var<T> a, Var<T> b) {
  if (a.rows() != b.rows()) throw std::invalid_argument("concat_cols: row counts differ");
  Mat<T> out(a.rows(), a.cols() + b.cols());
  out << a.value(), b.value();
  return a.tape->record(std::move(out), {a, b},
                        [a, b](Tape<T>& tp, const Mat<T>& g, const Mat<T>&) {
                          const Index ca = tp.value(a).cols();
                          if (tp.requires_grad(a)) tp.accumulate(a, g.leftCols(ca));
                          if (tp.requires_grad(b)) tp.accumulate(b, g.rightCols(g.cols() - ca));
                        });
}

template <typename T>
Var<T> slice_cols(Var<T> a, Index begin, Index count) {
  if (begin < 0 || count < 0 || begin + count > a.cols()) {
    throw std::invalid_argument("slice_cols: range out of bounds");
  }
  Mat<T> out = a.value().middleCols(begin, count);
  return a.tape->record(std::move(out), {a},
                        [a, begin](Tape<T>& tp, const Mat<T>& g, const Mat<T>&) {
                          tp.accumulate_block(a, 0, begin, g);
                        });
}

template <typename T>
Var<T> slice_rows(Var<T> a, Index begin, Index count) {
  if (begin < 0 || count < 0 || begin + count > a.rows()) {
    throw std::invalid_argument("slice_rows: range out of bounds");
  }
  Mat<T> out = a.value().middleRows(begin, count);
  return a.tape->record(std::move(out), {a},
                        [a, begin](Tape<T>& tp, const Mat<T>& g, const Mat<T>&) {
                          tp.accumulate_block(a, begin, 0, g);
                        });
}

template <typename T>
Var<T> concat_rows(const std::vector<Var<T>>& parts) {
  if (parts.empty()) throw std::invalid_argument("concat_rows: no parts");
  Tape<T>& t = *parts.front().tape;
  Index rows = 0;
  const Index cols = parts.front().cols();
  for (const Var<T>& p : parts) {
    if (p.cols() != cols) throw std::invalid_argument("concat_rows: column counts differ");
    rows += p.rows();
  }
  Mat<T> out(rows, cols);
  Index at = 0;
  for (const Var<T>& p : parts) {
    out.middleRows(at, p.rows()) = p.value();
    at += p.rows();
  }
  return t.record(std::move(out), parts, [parts](Tape<T>& tp, const Mat<T>& g, const Mat<T>&) {
    Index offset = 0;
    for (const Var<T>& p : parts) {
      const Index r = tp.value(p).rows();
      if (tp.requires_grad(p)) tp.accumulate(p, g.middleRows(offset, r));
      offset += r;
    }
  });
}

template <typename T>
Var<T> stop_gradient(Var<T> a) {
  return a.tape->constant(a.value());
}

template <typename T>
Var<T> reshape(Var<T> a, Index rows, Index cols) {
  if (rows * cols != a.value().size()) throw std::invalid_argument("reshape: size changes");
  Mat<T> out = Eigen::Map<const Mat<T>>(a.value().data(), rows, cols);
  return a.tape->record(std::move(out), {a}, [a](Tape<T>& tp, const Mat<T>& g, const Mat<T>&) {
    const Mat<T>& v = tp.value(a);
    tp.accumulate(a, Eigen::Map<const Mat<T>>(g.data(), v.rows(), v.cols()));
  });
}

template <typename T>
Var<T> repeat_rows(Var<T> a, Index times) {
  const Mat<T>& av = a.value();
  Mat<T> out(av.rows() * times, av.cols());
  for (Index i = 0; i < av.rows(); ++i) out.middleRows(i * times, times).rowwise() = av.row(i);
  return a.tape->record(std::move(out), {a},
                        [a, times](Tape<T>& tp, const Mat<T>& g, const Mat<T>&) {
                          const Mat<T>& v = tp.value(a);
                          Mat<T> ga(v.rows(), v.cols());
                          for (Index i = 0; i < v.rows(); ++i)
                            ga.row(i) = g.middleRows(i * times, times).colwise().sum();
                          tp.accumulate(a, ga);
                        });
}

template <typename T>
Var<T> tile_rows(Var<T> a, Index times) {
  Mat<T> out = a.value().replicate(times, 1);
  return a.tape->record(std::move(out), {a},
                        [a, times](Tape<T>& tp, const Mat<T>& g, const Mat<T>&) {
                          const Index r = tp.value(a).rows();
                          Mat<T> ga = g.topRows(r);
                          for (Index k = 1; k < times; ++k) ga += g.middleRows(k * r, r);
                          tp.accumulate(a, ga);
                        });
}

template <typename T>
Var<T> repeat_cols(Var<T> a, Index times) {
  const Mat<T>& av = a.value();
  Mat<T> out(av.rows(), av.cols() * times);
  for (Index j = 0; j < av.cols(); ++j) out.middleCols(j * times, times).colwise() = av.col(j);
  return a.tape->record(std::move(out), {a},
                        [a, times](Tape<T>& tp, const Mat<T>& g, const Mat<T>&) {
                          const Mat<T>& v = tp.value(a);
                          Mat<T> ga(v.rows(), v.cols());
                          for (Index j = 0; j < v.cols(); ++j)
                            ga.col(j) = g.middleCols(j * times, times).rowwise().sum();
                          tp.accumulate(a, ga);
                        });
}

template <typename T>
Var<T> select(const MatrixT<T>& mask, Var<T> a, Var<T> b) {
  if (mask.rows() != a.rows() || mask.cols() != a.cols() || a.rows() != b.rows() ||
      a.cols() != b.cols()) {
    throw std::invalid_argument("select: shapes differ (mask " + std::to_string(mask.rows()) + "x" +
                                std::to_string(mask.cols()) + ", operands " +
                                std::to_string(a.rows()) + "x" + std::to_string(a.cols()) +
                                " and " + std::to_string(b.rows()) + "x" +
                                std::to_string(b.cols()) + ")");
  }
  Mat<T> out = (mask.array() != T(0)).select(a.value(), b.value());
  return a.tape->record(std::move(out), {a, b},
                        [a, b, mask](Tape<T>& tp, const Mat<T>& g, const Mat<T>&) {
                          if (tp.requires_grad(a))
                            tp.accumulate(a, (mask.array() != T(0)).select(g, T(0)));
                          if (tp.requires_grad(b))
                            tp.accumulate(b, (mask.array() != T(0)).select(T(0), g));
                        });
}

#define SA_RL_INSTANTIATE_TAPE(T)                                                           \
  template class Tape<T>;                                                                   \
  template Var<T> operator+(Var<T>, Var<T>);                                                \
  template Var<T> operator-(Var<T>, Var<T>);                                                \
  template Var<T> operator*(Var<T>, Var<T>);                                                \
  template Var<T> operator/(Var<T>, Var<T>);                                                \
  template Var<T> operator-(Var<T>);                                                        \
  template Var<T> operator+(Var<T>, T);                                                     \
  template Var<T> operator*(Var<T>, T);                                                     \
  template Var<T> matmul(Var<T>, Var<T>);                                                   \
  template Var<T> linear(Var<T>, Var<T>, Var<T>);                                           \
  template Var<T> tanh(Var<T>);                                                             \
  template Var<T> relu(Var<T>);                                                             \
  template Var<T> exp(Var<T>);                                                              \
  template Var<T> log(Var<T>);                                                              \
  template Var<T> square(Var<T>);                                                           \
  template Var<T> abs(Var<T>);                                                              \
  template Var<T> clamp(Var<T>, T, T);                                                      \
  template Var<T> minimum(Var<T>, Var<T>);                                                  \
  template Var<T> maximum(Var<T>, Var<T>);                                                  \
  template Var<T> huber(Var<T>, T);                                                         \
  template Var<T> sum(Var<T>);                                                              \
  template Var<T> mean(Var<T>);                                                             \
  template Var<T> row_sum(Var<T>);                                                          \
  template Var<T> row_max(Var<T>);                                                          \
  template Var<T> log_softmax(Var<T>);                                                      \
  template Var<T> gather(Var<T>, const std::vector<int>&);                                  \
  template Var<T> concat_cols(Var<T>, Var<T>);                                              \
  template Var<T> slice_cols(Var<T>, Index, Index);                                         \
  template Var<T> slice_rows(Var<T>, Index, Index);                                         \
  template Var<T> concat_rows(const std::vector<Var<T>>&);                                  \
  template Var<T> stop_gradient(Var<T>);                                                    \
  template Var<T> reshape(Var<T>, Index, Index);                                            \
  template Var<T> repeat_rows(Var<T>, Index);                                               \
  template Var<T> tile_rows(Var<T>, Index);                                                 \
  template Var<T> repeat_cols(Var<T>, Index);                                               \
  template Var<T> select(const MatrixT<T>&, Var<T>, Var<T>);
SA_RL_INSTANTIATE_TAPE(float)
SA_RL_INSTANTIATE_TAPE(double)

}  // namespace sa_rl::nn
