#include "sa_rl/nn/optimizer.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace sa_rl::nn {
namespace {

void check_sizes(size_t expected, const std::vector<float>& params,
                 const std::vector<float>& grads) {
  if (params.size() != expected || grads.size() != expected) {
    throw std::invalid_argument("optimizer: expected " + std::to_string(expected) +
                                " parameters and gradients, got " + std::to_string(params.size()) +
                                " and " + std::to_string(grads.size()));
  }
}

}  // namespace

// The updates below are plain loops, not Eigen maps over the vectors: Eigen peels unaligned
// leading elements into scalar code that rounds differently (no fused multiply-add) from its
// packet code, and std::vector's alignment changes from run to run; that broke bit-identical
// seeded runs.
float clip_grad_norm(std::vector<float>& grads, float max_norm) {
  double sum = 0;  // in double: ~1e5 squares of floats lose digits otherwise
  for (float g : grads) sum += static_cast<double>(g) * g;
  const float norm = static_cast<float>(std::sqrt(sum));
  if (max_norm > 0 && norm > max_norm) {
    const float scale = max_norm / (norm + 1e-6f);
    for (float& g : grads) g *= scale;
  }
  return norm;
}

Adam::Adam(size_t size, AdamOptions options) : options_(options), m_(size, 0.0f), v_(size, 0.0f) {}

float Adam::step(std::vector<float>& params, std::vector<float>& grads) {
  check_sizes(m_.size(), params, grads);
  const float norm = clip_grad_norm(grads, options_.max_grad_norm);
  ++t_;
  const float b1 = options_.beta1, b2 = options_.beta2;
  const float c1 = 1.0f - std::pow(b1, static_cast<float>(t_));
  const float c2 = 1.0f - std::pow(b2, static_cast<float>(t_));
  const float step = options_.learning_rate / c1;
  const float root_c2 = std::sqrt(c2);
  for (size_t i = 0; i < params.size(); ++i) {
    const float g = grads[i];
    m_[i] = b1 * m_[i] + (1.0f - b1) * g;
    v_[i] = b2 * v_[i] + (1.0f - b2) * g * g;
    params[i] -= step * m_[i] / (std::sqrt(v_[i]) / root_c2 + options_.epsilon);
  }
  return norm;
}

void Adam::restore(std::vector<float> m, std::vector<float> v, long steps) {
  if (m.size() != m_.size() || v.size() != v_.size() || steps < 0) {
    throw std::invalid_argument("adam: restored state does not match the parameter count");
  }
  m_ = std::move(m);
  v_ = std::move(v);
  t_ = steps;
}

Sgd::Sgd(size_t size, SgdOptions options) : options_(options), velocity_(size, 0.0f) {}

float Sgd::step(std::vector<float>& params, std::vector<float>& grads) {
  check_sizes(velocity_.size(), params, grads);
  const float norm = clip_grad_norm(grads, options_.max_grad_norm);
  const float lr = options_.learning_rate, mu = options_.momentum;
  for (size_t i = 0; i < params.size(); ++i) {
    if (mu > 0) {
      velocity_[i] = mu * velocity_[i] + grads[i];
      params[i] -= lr * velocity_[i];
    } else {
      params[i] -= lr * grads[i];
    }
  }
  return norm;
}

}  // namespace sa_rl::nn
