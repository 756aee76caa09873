#include "sa_rl/nn/optimizer.h"

#include <Eigen/Core>
#include <cmath>
#include <stdexcept>
#include <string>

namespace sa_rl::nn {
namespace {

using Vec = Eigen::Map<Eigen::VectorXf>;

void check_sizes(size_t expected, const std::vector<float>& params,
                 const std::vector<float>& grads) {
  if (params.size() != expected || grads.size() != expected) {
    throw std::invalid_argument("optimizer: expected " + std::to_string(expected) +
                                " parameters and gradients, got " + std::to_string(params.size()) +
                                " and " + std::to_string(grads.size()));
  }
}

}  // namespace

float clip_grad_norm(std::vector<float>& grads, float max_norm) {
  Vec g(grads.data(), static_cast<Eigen::Index>(grads.size()));
  // Accumulate in double: the sum of squares of ~1e5 floats loses digits otherwise.
  const float norm = static_cast<float>(std::sqrt(g.cast<double>().squaredNorm()));
  if (max_norm > 0 && norm > max_norm) g *= max_norm / (norm + 1e-6f);
  return norm;
}

Adam::Adam(size_t size, AdamOptions options) : options_(options), m_(size, 0.0f), v_(size, 0.0f) {}

float Adam::step(std::vector<float>& params, std::vector<float>& grads) {
  check_sizes(m_.size(), params, grads);
  const float norm = clip_grad_norm(grads, options_.max_grad_norm);
  ++t_;
  const Eigen::Index n = static_cast<Eigen::Index>(params.size());
  Vec p(params.data(), n), g(grads.data(), n), m(m_.data(), n), v(v_.data(), n);
  const float b1 = options_.beta1, b2 = options_.beta2;
  m = b1 * m + (1.0f - b1) * g;
  v = b2 * v + (1.0f - b2) * g.cwiseProduct(g);
  const float c1 = 1.0f - std::pow(b1, static_cast<float>(t_));
  const float c2 = 1.0f - std::pow(b2, static_cast<float>(t_));
  const float step = options_.learning_rate / c1;
  p.array() -= step * m.array() / (v.array().sqrt() / std::sqrt(c2) + options_.epsilon);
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
  const Eigen::Index n = static_cast<Eigen::Index>(params.size());
  Vec p(params.data(), n), g(grads.data(), n), vel(velocity_.data(), n);
  if (options_.momentum > 0) {
    vel = options_.momentum * vel + g;
    p -= options_.learning_rate * vel;
  } else {
    p -= options_.learning_rate * g;
  }
  return norm;
}

}  // namespace sa_rl::nn
