#include <gtest/gtest.h>

#include <cmath>

#include "sa_rl/nn/optimizer.h"

namespace sa_rl::nn {
namespace {

// f(x) = sum_i a_i (x_i - c_i)^2 with very different curvatures.
struct Quadratic {
  std::vector<float> a = {0.1f, 1.0f, 10.0f, 100.0f};
  std::vector<float> c = {1.0f, -2.0f, 0.5f, 3.0f};
  std::vector<float> grad(const std::vector<float>& x) const {
    std::vector<float> g(x.size());
    for (size_t i = 0; i < x.size(); ++i) g[i] = 2 * a[i] * (x[i] - c[i]);
    return g;
  }
};

TEST(Adam, ConvergesOnAQuadratic) {
  Quadratic f;
  std::vector<float> x(4, 0.0f);
  AdamOptions o;
  o.learning_rate = 0.05f;
  Adam adam(4, o);
  for (int it = 0; it < 3000; ++it) {
    std::vector<float> g = f.grad(x);
    adam.step(x, g);
  }
  for (size_t i = 0; i < x.size(); ++i) EXPECT_NEAR(x[i], f.c[i], 1e-3) << i;
  EXPECT_EQ(adam.steps(), 3000);
}

TEST(Adam, FirstStepMovesEachCoordinateByTheLearningRate) {
  // With bias correction, step 1 is lr * g / (|g| + eps) = lr * sign(g).
  std::vector<float> x = {0.0f, 0.0f, 0.0f}, g = {1e-3f, -5.0f, 200.0f};
  AdamOptions o;
  o.learning_rate = 0.1f;
  Adam adam(3, o);
  adam.step(x, g);
  EXPECT_NEAR(x[0], -0.1f, 1e-5);
  EXPECT_NEAR(x[1], 0.1f, 1e-6);
  EXPECT_NEAR(x[2], -0.1f, 1e-6);
}

TEST(Adam, RestoredStateContinuesIdentically) {
  Quadratic f;
  std::vector<float> x1(4, 0.0f);
  Adam a1(4, AdamOptions{});
  for (int i = 0; i < 10; ++i) {
    auto g = f.grad(x1);
    a1.step(x1, g);
  }
  Adam a2(4, AdamOptions{});
  a2.restore(a1.first_moment(), a1.second_moment(), a1.steps());
  std::vector<float> x2 = x1;
  for (int i = 0; i < 10; ++i) {
    auto g1 = f.grad(x1);
    a1.step(x1, g1);
    auto g2 = f.grad(x2);
    a2.step(x2, g2);
  }
  EXPECT_EQ(x1, x2);
  EXPECT_THROW(a2.restore({1.0f}, {1.0f}, 1), std::invalid_argument);
}

TEST(Optimizer, GlobalNormClipping) {
  std::vector<float> g = {3.0f, 4.0f};
  EXPECT_FLOAT_EQ(clip_grad_norm(g, 1.0f), 5.0f);
  EXPECT_NEAR(std::hypot(g[0], g[1]), 1.0, 1e-5);
  EXPECT_NEAR(g[0] / g[1], 0.75, 1e-6);  // direction kept
  std::vector<float> small = {0.3f, 0.4f};
  clip_grad_norm(small, 1.0f);
  EXPECT_EQ(small, (std::vector<float>{0.3f, 0.4f}));
  std::vector<float> x = {0.0f, 0.0f}, big = {300.0f, 400.0f};
  AdamOptions o;
  o.max_grad_norm = 0.5f;
  Adam adam(2, o);
  EXPECT_FLOAT_EQ(adam.step(x, big), 500.0f);  // returns the norm before clipping
  EXPECT_NEAR(std::hypot(big[0], big[1]), 0.5, 1e-5);
}

TEST(Sgd, ConvergesWithAndWithoutMomentum) {
  for (float momentum : {0.0f, 0.9f}) {
    Quadratic f;
    f.a = {0.5f, 1.0f, 2.0f, 4.0f};
    std::vector<float> x(4, 0.0f);
    SgdOptions o;
    o.learning_rate = 0.02f;
    o.momentum = momentum;
    Sgd sgd(4, o);
    for (int it = 0; it < 5000; ++it) {
      auto g = f.grad(x);
      sgd.step(x, g);
    }
    for (size_t i = 0; i < x.size(); ++i) EXPECT_NEAR(x[i], f.c[i], 1e-3);
  }
}

TEST(Optimizer, RejectsMismatchedSizes) {
  Adam adam(3, AdamOptions{});
  std::vector<float> x(2), g(2);
  EXPECT_THROW(adam.step(x, g), std::invalid_argument);
}

}  // namespace
}  // namespace sa_rl::nn
