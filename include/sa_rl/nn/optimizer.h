#pragma once

#include <cstddef>
#include <utility>
#include <vector>

namespace sa_rl::nn {

// Scales `grads` so that their global l2 norm is at most max_norm; returns the norm before
// scaling. max_norm <= 0 disables clipping.
float clip_grad_norm(std::vector<float>& grads, float max_norm);

struct AdamOptions {
  float learning_rate = 3e-4f;
  float beta1 = 0.9f;
  float beta2 = 0.999f;
  float epsilon = 1e-8f;       // PyTorch's default, the reference's optimizer
  float max_grad_norm = 0.0f;  // <= 0: no clipping
};

// What a checkpoint keeps of an Adam optimizer: its step count and both moments.
struct AdamState {
  long steps = 0;
  std::vector<float> m, v;
};

// Adam over one flat parameter vector (PyTorch's update rule, bias-corrected).
class Adam {
 public:
  Adam(size_t size, AdamOptions options);
  // One update; clips `grads` in place if configured. Returns the gradient norm before clipping.
  float step(std::vector<float>& params, std::vector<float>& grads);
  AdamOptions& options() { return options_; }
  long steps() const { return t_; }

  // State for checkpoints: first and second moments and the step count.
  const std::vector<float>& first_moment() const { return m_; }
  const std::vector<float>& second_moment() const { return v_; }
  AdamState state() const { return {t_, m_, v_}; }
  // Throws std::invalid_argument if the moments do not match the parameter count.
  void restore(std::vector<float> m, std::vector<float> v, long steps);
  void restore(AdamState s) { restore(std::move(s.m), std::move(s.v), s.steps); }
  // Whether `s` fits this optimizer (same sizes, steps >= 0).
  bool fits(const AdamState& s) const {
    return s.m.size() == m_.size() && s.v.size() == v_.size() && s.steps >= 0;
  }

 private:
  AdamOptions options_;
  std::vector<float> m_, v_;
  long t_ = 0;
};

struct SgdOptions {
  float learning_rate = 1e-2f;
  float momentum = 0.0f;
  float max_grad_norm = 0.0f;
};

class Sgd {
 public:
  Sgd(size_t size, SgdOptions options);
  float step(std::vector<float>& params, std::vector<float>& grads);

 private:
  SgdOptions options_;
  std::vector<float> velocity_;
};

}  // namespace sa_rl::nn
