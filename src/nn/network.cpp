#include "sa_rl/nn/network.h"

#include <Eigen/QR>
#include <cmath>
#include <stdexcept>

#include "sa_rl/common/error.h"

namespace sa_rl::nn {

std::string to_string(Activation a) {
  switch (a) {
    case Activation::kIdentity:
      return "identity";
    case Activation::kTanh:
      return "tanh";
    case Activation::kRelu:
      return "relu";
  }
  return "?";
}

Activation activation_from_string(const std::string& name) {
  if (name == "identity") return Activation::kIdentity;
  if (name == "tanh") return Activation::kTanh;
  if (name == "relu") return Activation::kRelu;
  throw InputError("unknown activation '" + name + "' (expected identity, tanh or relu)");
}

std::string to_string(LayerType t) {
  switch (t) {
    case LayerType::kDense:
      return "dense";
    case LayerType::kConv2d:
      return "conv2d";
    case LayerType::kFlatten:
      return "flatten";
  }
  return "?";
}

template <typename T>
Var<T> activate(Var<T> x, Activation a) {
  switch (a) {
    case Activation::kTanh:
      return tanh(x);
    case Activation::kRelu:
      return relu(x);
    case Activation::kIdentity:
      break;
  }
  return x;
}

bool ParameterLayout::operator==(const ParameterLayout& o) const {
  if (total != o.total || tensors.size() != o.tensors.size()) return false;
  for (size_t i = 0; i < tensors.size(); ++i) {
    const ParameterTensor &a = tensors[i], &b = o.tensors[i];
    if (a.name != b.name || a.shape != b.shape || a.offset != b.offset || a.size != b.size) {
      return false;
    }
  }
  return true;
}

template <typename T>
BasicNetwork<T>::BasicNetwork(int input_size) : input_size_(input_size) {
  if (input_size <= 0) throw std::invalid_argument("network: input size must be positive");
  shape_[0] = input_size;
}

template <typename T>
BasicNetwork<T>::BasicNetwork(int channels, int height, int width)
    : input_size_(channels * height * width), shape_{channels, height, width}, spatial_(true) {
  if (channels <= 0 || height <= 0 || width <= 0) {
    throw std::invalid_argument("network: image dimensions must be positive");
  }
}

template <typename T>
int BasicNetwork<T>::output_size() const {
  return layers_.empty() ? input_size_ : layers_.back().out;
}

template <typename T>
void BasicNetwork<T>::add_layer(LayerSpec spec, std::vector<int> weight_shape, int bias_size) {
  const std::string prefix = "layers." + std::to_string(layers_.size()) + ".";
  if (!weight_shape.empty()) {
    size_t n = 1;
    for (int d : weight_shape) n *= static_cast<size_t>(d);
    layout_.tensors.push_back({prefix + "weight", weight_shape, layout_.total, n});
    layout_.total += n;
    layout_.tensors.push_back(
        {prefix + "bias", {bias_size}, layout_.total, static_cast<size_t>(bias_size)});
    layout_.total += static_cast<size_t>(bias_size);
  }
  params_.resize(layout_.total, T(0));
  layers_.push_back(spec);
}

template <typename T>
BasicNetwork<T>& BasicNetwork<T>::dense(int out, Activation activation) {
  if (input_size_ <= 0) throw std::invalid_argument("network: set the input size first");
  if (spatial_) throw std::invalid_argument("network: add flatten() before a dense layer");
  if (out <= 0) throw std::invalid_argument("network: dense output size must be positive");
  LayerSpec spec;
  spec.type = LayerType::kDense;
  spec.activation = activation;
  spec.in = output_size();
  spec.out = out;
  add_layer(spec, {out, spec.in}, out);
  shape_[0] = out;
  shape_[1] = shape_[2] = 1;
  return *this;
}

template <typename T>
BasicNetwork<T>& BasicNetwork<T>::conv2d(int out_channels, int kernel, int stride, int padding,
                                         Activation activation) {
  if (!spatial_) throw std::invalid_argument("network: conv2d needs an image input");
  LayerSpec spec;
  spec.type = LayerType::kConv2d;
  spec.activation = activation;
  Conv2dShape& c = spec.conv;
  c.in_channels = shape_[0];
  c.in_height = shape_[1];
  c.in_width = shape_[2];
  c.out_channels = out_channels;
  c.kernel_height = c.kernel_width = kernel;
  c.stride = stride;
  c.padding = padding;
  if (out_channels <= 0 || kernel <= 0 || stride <= 0 || padding < 0 || c.out_height() <= 0 ||
      c.out_width() <= 0) {
    throw std::invalid_argument("network: invalid conv2d shape");
  }
  spec.in = c.in_size();
  spec.out = c.out_size();
  add_layer(spec, {out_channels, c.in_channels, kernel, kernel}, out_channels);
  shape_[0] = out_channels;
  shape_[1] = c.out_height();
  shape_[2] = c.out_width();
  return *this;
}

template <typename T>
BasicNetwork<T>& BasicNetwork<T>::flatten() {
  if (!spatial_) throw std::invalid_argument("network: flatten needs an image input");
  LayerSpec spec;
  spec.type = LayerType::kFlatten;
  spec.in = spec.out = output_size();
  add_layer(spec, {}, 0);
  spatial_ = false;
  shape_[0] = spec.out;
  shape_[1] = shape_[2] = 1;
  return *this;
}

template <typename T>
BasicNetwork<T> BasicNetwork<T>::mlp(int input_size, const std::vector<int>& hidden,
                                     int output_size, Activation hidden_activation,
                                     Activation output_activation) {
  BasicNetwork<T> net(input_size);
  for (int h : hidden) net.dense(h, hidden_activation);
  net.dense(output_size, output_activation);
  return net;
}

template <typename T>
void BasicNetwork<T>::set_parameters(const std::vector<T>& params) {
  if (params.size() != layout_.total) {
    throw std::invalid_argument("network: " + std::to_string(params.size()) +
                                " parameters given, layout has " + std::to_string(layout_.total));
  }
  params_ = params;
}

namespace {

// The weight tensor of layer i is the one whose name ends in ".weight"; its fan-in is the
// product of all dimensions but the first.
size_t fan_in(const ParameterTensor& w) { return w.size / static_cast<size_t>(w.shape[0]); }

}  // namespace

template <typename T>
void BasicNetwork<T>::initialize_uniform(Rng& rng) {
  for (size_t t = 0; t + 1 < layout_.tensors.size(); t += 2) {
    const ParameterTensor& w = layout_.tensors[t];
    const ParameterTensor& b = layout_.tensors[t + 1];
    const double bound = 1.0 / std::sqrt(static_cast<double>(fan_in(w)));
    for (size_t i = 0; i < w.size; ++i) params_[w.offset + i] = T(rng.uniform(-bound, bound));
    for (size_t i = 0; i < b.size; ++i) params_[b.offset + i] = T(rng.uniform(-bound, bound));
  }
}

template <typename T>
void BasicNetwork<T>::initialize_orthogonal(Rng& rng, double gain, double output_gain) {
  for (size_t t = 0; t + 1 < layout_.tensors.size(); t += 2) {
    const ParameterTensor& w = layout_.tensors[t];
    const ParameterTensor& b = layout_.tensors[t + 1];
    const bool last = t + 2 == layout_.tensors.size();
    const Eigen::Index rows = w.shape[0], cols = static_cast<Eigen::Index>(fan_in(w));
    // QR of a Gaussian matrix (taller side first) gives orthonormal rows or columns; the sign
    // fix makes the distribution uniform (Haar).
    const Eigen::Index big = std::max(rows, cols), small = std::min(rows, cols);
    Eigen::MatrixXd a(big, small);
    for (Eigen::Index i = 0; i < a.size(); ++i) a.data()[i] = rng.normal();
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(a);
    Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(big, small);
    const Eigen::MatrixXd r = qr.matrixQR().topRows(small).template triangularView<Eigen::Upper>();
    for (Eigen::Index j = 0; j < small; ++j) {
      if (r(j, j) < 0) q.col(j) = -q.col(j);
    }
    const Eigen::MatrixXd m = rows >= cols ? q : Eigen::MatrixXd(q.transpose());
    const double g = last ? output_gain : gain;
    for (Eigen::Index i = 0; i < rows; ++i) {
      for (Eigen::Index j = 0; j < cols; ++j) {
        params_[w.offset + static_cast<size_t>(i * cols + j)] = T(g * m(i, j));
      }
    }
    for (size_t i = 0; i < b.size; ++i) params_[b.offset + i] = T(0);
  }
}

template <typename T>
Var<T> BasicNetwork<T>::forward(Tape<T>& tape, Var<T> x, std::vector<T>* grad) const {
  if (x.cols() != input_size_) {
    throw std::invalid_argument("network: input has " + std::to_string(x.cols()) +
                                " columns, expected " + std::to_string(input_size_));
  }
  if (grad != nullptr && grad->size() != layout_.total) {
    throw std::invalid_argument("network: gradient buffer has the wrong size");
  }
  size_t tensor = 0;
  auto param = [&](const ParameterTensor& p, Eigen::Index rows, Eigen::Index cols) {
    return tape.parameter(params_.data() + p.offset, rows, cols,
                          grad != nullptr ? grad->data() + p.offset : nullptr);
  };
  Var<T> h = x;
  for (const LayerSpec& layer : layers_) {
    if (layer.type == LayerType::kFlatten) continue;  // rows are already flat
    const ParameterTensor& w = layout_.tensors[tensor];
    const ParameterTensor& b = layout_.tensors[tensor + 1];
    tensor += 2;
    const Eigen::Index fan = static_cast<Eigen::Index>(fan_in(w));
    Var<T> wv = param(w, w.shape[0], fan);
    Var<T> bv = param(b, 1, static_cast<Eigen::Index>(b.size));
    h = layer.type == LayerType::kDense ? linear(h, wv, bv)
                                        : sa_rl::nn::conv2d(h, wv, bv, layer.conv);
    h = activate(h, layer.activation);
  }
  return h;
}

template <typename T>
MatrixT<T> BasicNetwork<T>::predict(const MatrixT<T>& x) const {
  // The tape-free pass: the tape's values without copying the weights onto a tape (an actor's
  // per-step forward on one state).
  return InputGradient<T>(*this).forward(x);
}

template <typename T>
InputGradient<T>::InputGradient(const BasicNetwork<T>& net) : input_size_(net.input_size()) {
  size_t tensor = 0;
  for (const LayerSpec& layer : net.layers()) {
    if (layer.type == LayerType::kFlatten) continue;
    const ParameterTensor& w = net.layout().tensors[tensor];
    const ParameterTensor& b = net.layout().tensors[tensor + 1];
    tensor += 2;
    const Eigen::Index rows = w.shape[0], cols = static_cast<Eigen::Index>(fan_in(w));
    weights_.emplace_back(net.parameters().data() + w.offset, rows, cols);
    biases_.emplace_back(net.parameters().data() + b.offset, 1, static_cast<Eigen::Index>(b.size));
    activations_.push_back(layer.activation);
    convs_.push_back(layer.type == LayerType::kConv2d ? std::make_optional(layer.conv)
                                                      : std::nullopt);
  }
  pre_.resize(weights_.size());
  post_.resize(weights_.size());
}

template <typename T>
const MatrixT<T>& InputGradient<T>::forward(const MatrixT<T>& x) {
  if (x.cols() != input_size_) {
    throw std::invalid_argument("network: input has " + std::to_string(x.cols()) +
                                " columns, expected " + std::to_string(input_size_));
  }
  if (weights_.empty()) {
    post_.assign(1, x);  // the identity's output (backward reads no layer's post_)
    return post_.back();
  }
  const MatrixT<T>* h = &x;
  for (size_t i = 0; i < weights_.size(); ++i) {
    MatrixT<T>& z = pre_[i];
    if (convs_[i]) {
      conv2d_rows<T>(*h, weights_[i], biases_[i], *convs_[i], z, col_);
    } else {
      z.resize(h->rows(), weights_[i].rows());
      z.noalias() = *h * weights_[i].transpose();  // linear(), as on the tape
      z.rowwise() += biases_[i].row(0);
    }
    switch (activations_[i]) {
      case Activation::kTanh:
        post_[i] = z.array().tanh();
        break;
      case Activation::kRelu:
        post_[i] = z.cwiseMax(T(0));
        break;
      case Activation::kIdentity:
        post_[i] = z;
        break;
    }
    h = &post_[i];
  }
  return post_.back();
}

namespace {

// Tape::accumulate's first assignment of a gradient (a product evaluated in place): assigning
// the same way keeps the sums in the tape's order.
template <typename T, typename Derived>
void assign_as_the_tape(MatrixT<T>& dst, const Eigen::MatrixBase<Derived>& value) {
  dst.resize(value.rows(), value.cols());
  dst.noalias() = value;
}

}  // namespace

template <typename T>
const MatrixT<T>& InputGradient<T>::backward(const MatrixT<T>& output_grad) {
  MatrixT<T>* g = &grad_a_;
  MatrixT<T>* next = &grad_b_;
  *g = output_grad;
  for (size_t i = weights_.size(); i-- > 0;) {
    switch (activations_[i]) {
      case Activation::kTanh:
        *g = g->array() * (T(1) - post_[i].array().square());
        break;
      case Activation::kRelu:
        *g = (pre_[i].array() > T(0)).select(*g, T(0));
        break;
      case Activation::kIdentity:
        break;
    }
    if (convs_[i]) {
      conv2d_input_gradient_rows<T>(*g, weights_[i], *convs_[i], *next, col_);
    } else {
      assign_as_the_tape(*next, *g * weights_[i]);  // linear()'s input gradient
    }
    std::swap(g, next);
  }
  return *g;
}

template class InputGradient<float>;
template class InputGradient<double>;

template Var<float> activate(Var<float>, Activation);
template Var<double> activate(Var<double>, Activation);
template class BasicNetwork<float>;
template class BasicNetwork<double>;

}  // namespace sa_rl::nn
