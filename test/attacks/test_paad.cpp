// PA-AD's actor: the directional objective's gradient against central differences, the
// perturbation on the ball's faces (each entry +-eps * scale or 0), and its sign: the reference's
// step moves the victim's action change against the direction, the other sign along it.

#include <gtest/gtest.h>

#include <cmath>

#include "sa_rl/attacks/ball_search.h"
#include "sa_rl/attacks/paad.h"

namespace sa_rl::attacks {
namespace {

nn::Network small_victim(int in, int out, uint64_t seed) {
  Rng rng(seed);
  nn::Network n =
      nn::Network::mlp(in, {16, 16}, out, nn::Activation::kTanh, nn::Activation::kIdentity);
  n.initialize_orthogonal(rng, std::sqrt(2.0), 1.0);
  return n;
}

nn::Matrix normal_matrix(int rows, int cols, uint64_t seed, double scale = 1.0) {
  Rng rng(seed);
  nn::Matrix m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i)
    m.data()[i] = static_cast<float>(scale * rng.normal());
  return m;
}

double cosine(const nn::Matrix& x, const nn::Matrix& d, Eigen::Index i) {
  return x.row(i).dot(d.row(i)) / (x.row(i).norm() * d.row(i).norm());
}

TEST(Paad, DirectionObjectiveGradientMatchesCentralDifferences) {
  const nn::Network victim = small_victim(5, 3, 1);
  const nn::Matrix s = normal_matrix(4, 5, 2), d = normal_matrix(4, 3, 3);
  const BallObjective f = paad_direction(victim, victim.predict(s), d);
  // Away from s itself, where the action change is 0 and the cosine is not smooth.
  const nn::Matrix at = s + normal_matrix(4, 5, 4, 0.3);
  nn::Matrix grad = nn::Matrix::Zero(4, 5);
  const nn::Matrix values = f(at, &grad);
  const float h = 1e-3f;
  for (Eigen::Index k = 0; k < at.size(); ++k) {
    nn::Matrix up = at, down = at;
    up.data()[k] += h;
    down.data()[k] -= h;
    const double numeric = (f(up, nullptr).sum() - f(down, nullptr).sum()) / (2 * h);
    EXPECT_NEAR(grad.data()[k], numeric, 2e-2 * std::max(1.0, std::abs(numeric))) << k;
  }
  // f = cos + |x| by its definition.
  const nn::Matrix x = victim.predict(at) - victim.predict(s);
  for (Eigen::Index i = 0; i < 4; ++i)
    EXPECT_NEAR(values(i, 0), cosine(x, d, i) + x.row(i).norm(), 1e-5);
}

TEST(Paad, ThePerturbationLiesOnTheBallsFaces) {
  const nn::Network victim = small_victim(6, 2, 5);
  const nn::Matrix s = normal_matrix(8, 6, 6), d = normal_matrix(8, 2, 7);
  const BallScale scale = {1, 2, 0.5f, 1, 1, 3};
  Rng rng(8);
  const double eps = 0.1;
  const nn::Matrix out = paad_perturb(victim, s, d, eps, scale, {}, rng);
  int on_face = 0;
  for (Eigen::Index i = 0; i < s.rows(); ++i)
    for (Eigen::Index j = 0; j < s.cols(); ++j) {
      const double delta = std::abs(out(i, j) - s(i, j)), w = eps * scale[static_cast<size_t>(j)];
      EXPECT_TRUE(std::abs(delta - w) < 1e-5 || delta < 1e-7) << i << "," << j << ": " << delta;
      on_face += std::abs(delta - w) < 1e-5;
    }
  EXPECT_EQ(on_face, s.size()) << "a smooth victim has no zero gradient entry";
  EXPECT_THROW(paad_perturb(victim, s, normal_matrix(8, 3, 1), eps, scale, {}, rng),
               std::invalid_argument);
}

// To first order the reference's step lowers cos + |x| and the other sign raises it: on a
// smooth victim at a small eps, the action change points against d with the reference's sign
// and along it with the other.
TEST(Paad, TheReferenceSignMovesTheActionAgainstTheDirection) {
  const nn::Network victim = small_victim(4, 3, 9);
  const nn::Matrix s = normal_matrix(64, 4, 10), d = normal_matrix(64, 3, 11);
  PaadActorOptions along;
  along.sign = PaadActorOptions::Sign::kAlong;
  Rng r1(12), r2(12);
  const nn::Matrix ref = paad_perturb(victim, s, d, 0.02, {}, {}, r1);
  const nn::Matrix alo = paad_perturb(victim, s, d, 0.02, {}, along, r2);
  const nn::Matrix a = victim.predict(s);
  const nn::Matrix x_ref = victim.predict(ref) - a, x_along = victim.predict(alo) - a;
  double cos_ref = 0, cos_along = 0;
  for (Eigen::Index i = 0; i < s.rows(); ++i) {
    cos_ref += cosine(x_ref, d, i) / s.rows();
    cos_along += cosine(x_along, d, i) / s.rows();
  }
  EXPECT_LT(cos_ref, -0.3) << "the reference's sign";
  EXPECT_GT(cos_along, 0.3) << "the Atari actors' sign";
}

}  // namespace
}  // namespace sa_rl::attacks
