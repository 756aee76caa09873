// The tape's convolution operations (nn/tape.h: conv2d, conv2d_transpose, conv2d_matrix) and the
// unfolding they share with InputGradient (im2col, col2im_add, the per-row conv arithmetic).

#include <algorithm>
#include <stdexcept>
#include <string>
#include <vector>

#include "sa_rl/nn/tape.h"

namespace sa_rl::nn {

using Eigen::Index;

template <typename T>
using Mat = MatrixT<T>;

template <typename T>
Var<T> conv2d_matrix(Var<T> w, const Conv2dShape& s) {
  const Mat<T>& wv = w.value();
  if (wv.rows() != s.out_channels || wv.cols() != s.patch_size()) {
    throw std::invalid_argument("conv2d_matrix: weight size does not match the layer shape");
  }
  // entry (o, oy, ox) x (c, iy, ix) = w(o, c, ki, kj) where the kernel tap lands on the pixel.
  struct Tap {
    Index row, col, weight;
  };
  std::vector<Tap> taps;
  const int oh = s.out_height(), ow = s.out_width(), k = s.kernel_height;
  for (int o = 0; o < s.out_channels; ++o)
    for (int oy = 0; oy < oh; ++oy)
      for (int ox = 0; ox < ow; ++ox)
        for (int c = 0; c < s.in_channels; ++c)
          for (int ki = 0; ki < k; ++ki)
            for (int kj = 0; kj < s.kernel_width; ++kj) {
              const int iy = oy * s.stride - s.padding + ki, ix = ox * s.stride - s.padding + kj;
              if (iy < 0 || iy >= s.in_height || ix < 0 || ix >= s.in_width) continue;
              taps.push_back({(o * oh + oy) * ow + ox, (c * s.in_height + iy) * s.in_width + ix,
                              o * s.patch_size() + (c * k + ki) * s.kernel_width + kj});
            }
  Mat<T> out = Mat<T>::Zero(s.out_size(), s.in_size());
  for (const Tap& t : taps) out(t.row, t.col) = wv.data()[t.weight];
  return w.tape->record(std::move(out), {w},
                        [w, taps](Tape<T>& tp, const Mat<T>& g, const Mat<T>&) {
                          const Mat<T>& v = tp.value(w);
                          Mat<T> gw = Mat<T>::Zero(v.rows(), v.cols());
                          for (const Tap& t : taps) gw.data()[t.weight] += g(t.row, t.col);
                          tp.accumulate(w, gw);
                        });
}

template <typename T>
void im2col(const T* x, const Conv2dShape& s, Mat<T>& col) {
  const int oh = s.out_height(), ow = s.out_width();
  col.resize(s.patch_size(), oh * ow);
  for (int c = 0; c < s.in_channels; ++c) {
    for (int ki = 0; ki < s.kernel_height; ++ki) {
      for (int kj = 0; kj < s.kernel_width; ++kj) {
        T* row = col.row((c * s.kernel_height + ki) * s.kernel_width + kj).data();
        if (s.stride == 1) {
          // Each output row reads a contiguous run of the input row (zeros where it pads).
          const int lo = std::max(0, s.padding - kj),
                    hi = std::min(ow, s.in_width + s.padding - kj);
          for (int oy = 0; oy < oh; ++oy) {
            const int iy = oy - s.padding + ki;
            T* out = row + oy * ow;
            if (iy < 0 || iy >= s.in_height || lo >= hi) {
              std::fill(out, out + ow, T(0));
              continue;
            }
            std::fill(out, out + lo, T(0));
            std::copy_n(x + (c * s.in_height + iy) * s.in_width + lo - s.padding + kj, hi - lo,
                        out + lo);
            std::fill(out + hi, out + ow, T(0));
          }
          continue;
        }
        for (int oy = 0; oy < oh; ++oy) {
          const int iy = oy * s.stride - s.padding + ki;
          for (int ox = 0; ox < ow; ++ox) {
            const int ix = ox * s.stride - s.padding + kj;
            const bool inside = iy >= 0 && iy < s.in_height && ix >= 0 && ix < s.in_width;
            row[oy * ow + ox] = inside ? x[(c * s.in_height + iy) * s.in_width + ix] : T(0);
          }
        }
      }
    }
  }
}

template <typename T>
void col2im_add(const Mat<T>& col, const Conv2dShape& s, T* dx) {
  const int oh = s.out_height(), ow = s.out_width();
  for (int c = 0; c < s.in_channels; ++c) {
    for (int ki = 0; ki < s.kernel_height; ++ki) {
      for (int kj = 0; kj < s.kernel_width; ++kj) {
        const T* row = col.row((c * s.kernel_height + ki) * s.kernel_width + kj).data();
        if (s.stride == 1) {
          const int lo = std::max(0, s.padding - kj),
                    hi = std::min(ow, s.in_width + s.padding - kj);
          for (int oy = 0; oy < oh; ++oy) {
            const int iy = oy - s.padding + ki;
            if (iy < 0 || iy >= s.in_height) continue;
            const int base = (c * s.in_height + iy) * s.in_width - s.padding + kj;  // + ox >= 0
            const T* r = row + oy * ow;
            for (int ox = lo; ox < hi; ++ox) dx[base + ox] += r[ox];
          }
          continue;
        }
        for (int oy = 0; oy < oh; ++oy) {
          const int iy = oy * s.stride - s.padding + ki;
          if (iy < 0 || iy >= s.in_height) continue;
          for (int ox = 0; ox < ow; ++ox) {
            const int ix = ox * s.stride - s.padding + kj;
            if (ix < 0 || ix >= s.in_width) continue;
            dx[(c * s.in_height + iy) * s.in_width + ix] += row[oy * ow + ox];
          }
        }
      }
    }
  }
}

template <typename T>
void conv2d_rows(const Mat<T>& x, Eigen::Ref<const Mat<T>> w, Eigen::Ref<const Mat<T>> bias,
                 const Conv2dShape& s, Mat<T>& out, Mat<T>& col) {
  const int hw = s.out_height() * s.out_width();
  out.resize(x.rows(), s.out_size());
  for (Index i = 0; i < x.rows(); ++i) {
    im2col(x.row(i).data(), s, col);
    Eigen::Map<Mat<T>> y(out.row(i).data(), s.out_channels, hw);
    y.noalias() = w * col;
    y.colwise() += bias.row(0).transpose();
  }
}

template <typename T>
void conv2d_input_gradient_rows(const Mat<T>& g, Eigen::Ref<const Mat<T>> w, const Conv2dShape& s,
                                Mat<T>& gx, Mat<T>& col) {
  const int hw = s.out_height() * s.out_width();
  gx.setZero(g.rows(), s.in_size());
  for (Index i = 0; i < g.rows(); ++i) {
    Eigen::Map<const Mat<T>> gi(g.row(i).data(), s.out_channels, hw);
    col.noalias() = w.transpose() * gi;
    col2im_add(col, s, gx.row(i).data());
  }
}

template <typename T>
Var<T> conv2d(Var<T> x, Var<T> w, Var<T> bias, const Conv2dShape& s) {
  const Mat<T>& xv = x.value();
  const Mat<T>& wv = w.value();
  if (s.out_height() <= 0 || s.out_width() <= 0 || s.stride <= 0) {
    throw std::invalid_argument("conv2d: kernel larger than the padded input or stride <= 0");
  }
  if (xv.cols() != s.in_size() || wv.rows() != s.out_channels || wv.cols() != s.patch_size() ||
      bias.rows() != 1 || bias.cols() != s.out_channels) {
    throw std::invalid_argument("conv2d: operand sizes do not match the layer shape");
  }
  const int hw = s.out_height() * s.out_width();
  Mat<T> out, col;
  conv2d_rows<T>(xv, wv, bias.value(), s, out, col);
  return x.tape->record(std::move(out), {x, w, bias},
                        [x, w, bias, s, hw](Tape<T>& tp, const Mat<T>& g, const Mat<T>&) {
                          const Mat<T>& xv2 = tp.value(x);
                          const Mat<T>& wv2 = tp.value(w);
                          // Input gradients alone (attacks, PGD) skip the weights' work.
                          const bool want_x = tp.requires_grad(x), want_w = tp.requires_grad(w),
                                     want_b = tp.requires_grad(bias);
                          Mat<T> gw = want_w ? Mat<T>::Zero(wv2.rows(), wv2.cols()) : Mat<T>();
                          Mat<T> gb = Mat<T>::Zero(1, s.out_channels);
                          Mat<T> col;
                          for (Index i = 0; i < xv2.rows(); ++i) {
                            Eigen::Map<const Mat<T>> gi(g.row(i).data(), s.out_channels, hw);
                            if (want_w) {
                              im2col(xv2.row(i).data(), s, col);
                              gw.noalias() += gi * col.transpose();
                            }
                            if (want_b) gb += gi.rowwise().sum().transpose();
                          }
                          if (want_x) {
                            Mat<T> gx;
                            conv2d_input_gradient_rows<T>(g, wv2, s, gx, col);
                            tp.accumulate(x, gx);
                          }
                          if (want_w) tp.accumulate(w, gw);
                          if (want_b) tp.accumulate(bias, gb);
                        });
}

template <typename T>
Var<T> conv2d_transpose(Var<T> a, Var<T> w, const Conv2dShape& s) {
  const Mat<T>& av = a.value();
  const Mat<T>& wv = w.value();
  if (av.cols() != s.out_size() || wv.rows() != s.out_channels || wv.cols() != s.patch_size()) {
    throw std::invalid_argument("conv2d_transpose: operand sizes do not match the layer shape");
  }
  const int hw = s.out_height() * s.out_width();
  Mat<T> out, dcol;
  conv2d_input_gradient_rows<T>(av, wv, s, out, dcol);
  // out = a M with M = conv2d_matrix(w): d/da = g M^T is the convolution of g, d/dw is the
  // convolution's weight gradient with g as its input and a as its output gradient.
  return a.tape->record(std::move(out), {a, w},
                        [a, w, s, hw](Tape<T>& tp, const Mat<T>& g, const Mat<T>&) {
                          const Mat<T>& av2 = tp.value(a);
                          const Mat<T>& wv2 = tp.value(w);
                          const bool want_a = tp.requires_grad(a), want_w = tp.requires_grad(w);
                          Mat<T> ga = want_a ? Mat<T>(av2.rows(), av2.cols()) : Mat<T>();
                          Mat<T> gw = Mat<T>::Zero(wv2.rows(), wv2.cols());
                          Mat<T> col;
                          for (Index i = 0; i < av2.rows(); ++i) {
                            im2col(g.row(i).data(), s, col);
                            if (want_a) {
                              Eigen::Map<Mat<T>> gai(ga.row(i).data(), s.out_channels, hw);
                              gai.noalias() = wv2 * col;
                            }
                            if (want_w) {
                              Eigen::Map<const Mat<T>> ai(av2.row(i).data(), s.out_channels, hw);
                              gw.noalias() += ai * col.transpose();
                            }
                          }
                          if (want_a) tp.accumulate(a, ga);
                          if (want_w) tp.accumulate(w, gw);
                        });
}

#define SA_RL_INSTANTIATE_TAPE_CONV(T)                                                     \
  template Var<T> conv2d_matrix(Var<T>, const Conv2dShape&);                                \
  template Var<T> conv2d_transpose(Var<T>, Var<T>, const Conv2dShape&);                     \
  template Var<T> conv2d(Var<T>, Var<T>, Var<T>, const Conv2dShape&);                       \
  template void im2col(const T*, const Conv2dShape&, MatrixT<T>&);                          \
  template void col2im_add(const MatrixT<T>&, const Conv2dShape&, T*);                      \
  template void conv2d_rows(const MatrixT<T>&, Eigen::Ref<const MatrixT<T>>,                \
                            Eigen::Ref<const MatrixT<T>>, const Conv2dShape&, MatrixT<T>&,  \
                            MatrixT<T>&);                                                   \
  template void conv2d_input_gradient_rows(const MatrixT<T>&, Eigen::Ref<const MatrixT<T>>, \
                                           const Conv2dShape&, MatrixT<T>&, MatrixT<T>&);

SA_RL_INSTANTIATE_TAPE_CONV(float)
SA_RL_INSTANTIATE_TAPE_CONV(double)

}  // namespace sa_rl::nn
