#pragma once

// Feed-forward networks over the tape: a list of layers whose parameters live in one contiguous
// vector described by a ParameterLayout. That vector is the single representation of a network's
// weights: the optimizer steps it, messages carry it, checkpoints and JSON files store it.

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "sa_rl/common/rng.h"
#include "sa_rl/nn/tape.h"

namespace sa_rl::nn {

enum class Activation { kIdentity, kTanh, kRelu };
enum class LayerType { kDense, kConv2d, kFlatten };

// Name as used in config and JSON files: "identity", "tanh", "relu".
std::string to_string(Activation a);
// Throws InputError listing the valid names.
Activation activation_from_string(const std::string& name);
std::string to_string(LayerType t);

template <typename T>
Var<T> activate(Var<T> x, Activation a);

struct LayerSpec {
  LayerType type = LayerType::kDense;
  Activation activation = Activation::kIdentity;
  int in = 0, out = 0;  // flattened sizes (all types)
  Conv2dShape conv;     // kConv2d only
};

// One named tensor inside the flat parameter vector; shapes are row-major.
struct ParameterTensor {
  std::string name;  // "layers.<i>.weight" / "layers.<i>.bias"
  std::vector<int> shape;
  size_t offset = 0;
  size_t size = 0;
};

struct ParameterLayout {
  std::vector<ParameterTensor> tensors;
  size_t total = 0;
  bool operator==(const ParameterLayout& o) const;
};

template <typename T>
class BasicNetwork {
 public:
  BasicNetwork() = default;
  // A network over flat inputs.
  explicit BasicNetwork(int input_size);
  // A network over images stored channel-major (C*H*W per row).
  BasicNetwork(int channels, int height, int width);

  // Builders; each throws std::invalid_argument on a shape mismatch.
  BasicNetwork& dense(int out, Activation activation);
  BasicNetwork& conv2d(int out_channels, int kernel, int stride, int padding,
                       Activation activation);
  BasicNetwork& flatten();

  static BasicNetwork mlp(int input_size, const std::vector<int>& hidden, int output_size,
                          Activation hidden_activation, Activation output_activation);

  int input_size() const { return input_size_; }
  int output_size() const;
  const std::vector<LayerSpec>& layers() const { return layers_; }
  const ParameterLayout& layout() const { return layout_; }
  std::vector<T>& parameters() { return params_; }
  const std::vector<T>& parameters() const { return params_; }
  // Throws std::invalid_argument if the size differs from layout().total.
  void set_parameters(const std::vector<T>& params);

  // PyTorch's default: weights and biases uniform in +-1/sqrt(fan_in).
  void initialize_uniform(Rng& rng);
  // Orthogonal weights (scaled by gain; the last layer by output_gain), zero biases: the
  // initialization of the reference PPO implementation.
  void initialize_orthogonal(Rng& rng, double gain, double output_gain);

  // Records the network on `tape`. If `grad` is given (sized layout().total), parameter
  // gradients are added into it by tape.backward().
  Var<T> forward(Tape<T>& tape, Var<T> x, std::vector<T>* grad = nullptr) const;
  // Inference without recording.
  MatrixT<T> predict(const MatrixT<T>& x) const;

  template <typename U>
  BasicNetwork<U> cast() const {
    BasicNetwork<U> out;
    out.input_size_ = input_size_;
    out.shape_ = shape_;
    out.spatial_ = spatial_;
    out.layers_ = layers_;
    out.layout_ = layout_;
    out.params_.assign(params_.begin(), params_.end());
    return out;
  }

 private:
  template <typename U>
  friend class BasicNetwork;

  void add_layer(LayerSpec spec, std::vector<int> weight_shape, int bias_size);

  int input_size_ = 0;
  std::array<int, 3> shape_ = {0, 1, 1};  // current (channels, height, width) while building
  bool spatial_ = false;
  std::vector<LayerSpec> layers_;
  ParameterLayout layout_;
  std::vector<T> params_;
};

using Network = BasicNetwork<float>;

// A network's forward pass and input gradient without a tape, for the inner loops that need only
// d/dx (SGLD, PGD and the attacks: ten or more passes per batch). It reads the network's weights
// in place, as the tape does (the network must outlive it; a copy was most of a single-state
// PGD-10 call's time); the arithmetic is forward()'s on a tape (the same Eigen expressions,
// evaluated the same way), so the values and gradients are identical to the tape's.
template <typename T>
class InputGradient {
 public:
  // Dense and conv layers (flatten layers are no-ops: rows are already flat); a network
  // without layers is the identity.
  explicit InputGradient(const BasicNetwork<T>& net);

  // y = f(x); keeps what backward needs.
  const MatrixT<T>& forward(const MatrixT<T>& x);
  // d/dx of sum(output_grad .* y) at the last forward's x; valid until the next backward.
  const MatrixT<T>& backward(const MatrixT<T>& output_grad);

 private:
  std::vector<Eigen::Map<const MatrixT<T>>> weights_, biases_;
  std::vector<Activation> activations_;
  std::vector<std::optional<Conv2dShape>> convs_;  // per layer: its shape if a conv layer
  std::vector<MatrixT<T>> pre_, post_;             // per layer, from the last forward
  MatrixT<T> grad_a_, grad_b_;  // backward's buffers, reused (the SGLD loop's calls)
  MatrixT<T> col_;              // a conv layer's patches of one sample
  int input_size_ = 0;
};

}  // namespace sa_rl::nn
