// PA-AD's actor: the directional objective's gradient against central differences, the
// perturbation on the ball's faces (each entry +-eps * scale or 0), and its sign: the reference's
// step moves the victim's action change against the direction, the other sign along it. The
// Atari actor for Q policies (PaadQ): on softmax(Q), from a zero start, along the direction.

#include <gtest/gtest.h>

#include <cmath>

#include "sa_rl/attacks/attack.h"
#include "sa_rl/attacks/ball_search.h"
#include "sa_rl/attacks/paad.h"
#include "sa_rl/common/error.h"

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

// `grad` (f's gradient at `at`, summed over rows) against central differences of each entry.
void expect_gradient_matches_central_differences(const BallObjective& f, const nn::Matrix& at,
                                                 const nn::Matrix& grad) {
  const float h = 1e-3f;
  for (Eigen::Index k = 0; k < at.size(); ++k) {
    nn::Matrix up = at, down = at;
    up.data()[k] += h;
    down.data()[k] -= h;
    const double numeric = (f(up, nullptr).sum() - f(down, nullptr).sum()) / (2 * h);
    EXPECT_NEAR(grad.data()[k], numeric, 2e-2 * std::max(1.0, std::abs(numeric))) << k;
  }
}

TEST(Paad, DirectionObjectiveGradientMatchesCentralDifferences) {
  const nn::Network victim = small_victim(5, 3, 1);
  const nn::Matrix s = normal_matrix(4, 5, 2), d = normal_matrix(4, 3, 3);
  const BallObjective f = paad_direction(victim, victim.predict(s), d);
  // Away from s itself, where the action change is 0 and the cosine is not smooth.
  const nn::Matrix at = s + normal_matrix(4, 5, 4, 0.3);
  nn::Matrix grad = nn::Matrix::Zero(4, 5);
  const nn::Matrix values = f(at, &grad);
  expect_gradient_matches_central_differences(f, at, grad);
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

nn::Matrix softmax(const nn::Matrix& q) {
  nn::Matrix p = (q.array().colwise() - q.rowwise().maxCoeff().array()).exp();
  return p.array().colwise() / p.rowwise().sum().array();
}

// The Atari objective on softmax(Q): its gradient against central differences away from s, and
// its value by the definition.
TEST(PaadQ, DirectionObjectiveOnTheActionDistributionMatchesCentralDifferences) {
  const nn::Network q = small_victim(5, 4, 21);
  const nn::Matrix s = normal_matrix(4, 5, 22), d = normal_matrix(4, 4, 23);
  const BallObjective f = paad_q_direction(q, softmax(q.predict(s)), d);
  const nn::Matrix at = s + normal_matrix(4, 5, 24, 0.3);
  nn::Matrix grad = nn::Matrix::Zero(4, 5);
  const nn::Matrix values = f(at, &grad);
  expect_gradient_matches_central_differences(f, at, grad);
  const nn::Matrix x = softmax(q.predict(at)) - softmax(q.predict(s));
  for (Eigen::Index i = 0; i < 4; ++i)
    EXPECT_NEAR(values(i, 0), cosine(x, d, i) + x.row(i).norm(), 1e-5);
}

// The director's |A| - 1 outputs complete to a direction whose entries sum to 0.
TEST(PaadQ, TheDirectorsActionCompletesToADirectionAlongTheSimplex) {
  const nn::Matrix a = normal_matrix(3, 4, 25);
  const nn::Matrix d = simplex_direction(a);
  ASSERT_EQ(d.cols(), 5);
  EXPECT_EQ(d.leftCols(4), a);
  for (Eigen::Index i = 0; i < 3; ++i) EXPECT_NEAR(d.row(i).sum(), 0.0, 1e-6);
}

// One FGSM step from the zero start, as the Atari code steps: every entry +-eps * scale (or 0),
// then clipped to the range; to first order the distribution moves along d. Against a random
// direction the move is along it on average, and at d = e_k - mean the probability of k rises.
TEST(PaadQ, ThePerturbationMovesTheDistributionAlongTheDirection) {
  const nn::Network q = small_victim(6, 3, 26);
  const nn::Matrix s = normal_matrix(64, 6, 27, 0.5);
  const nn::Matrix a = normal_matrix(64, 2, 28);
  const BallScale scale = {1, 2, 0.5f, 1, 1, 3};
  const double eps = 0.01;
  const nn::Matrix out = paad_q_perturb(q, s, a, eps, scale);
  for (Eigen::Index i = 0; i < s.rows(); ++i)
    for (Eigen::Index j = 0; j < s.cols(); ++j) {
      const double delta = std::abs(out(i, j) - s(i, j)), w = eps * scale[static_cast<size_t>(j)];
      ASSERT_TRUE(std::abs(delta - w) < 1e-6 || delta < 1e-8) << i << "," << j << ": " << delta;
    }
  const nn::Matrix d = simplex_direction(a);
  const nn::Matrix x = softmax(q.predict(out)) - softmax(q.predict(s));
  double mean_cos = 0;
  for (Eigen::Index i = 0; i < s.rows(); ++i) mean_cos += cosine(x, d, i) / s.rows();
  EXPECT_GT(mean_cos, 0.5);
  // Towards action 0: d = (2, -1, -1) / 3 up to scale, the director's (2, -1).
  nn::Matrix toward0(64, 2);
  toward0.col(0).setConstant(2.0f);
  toward0.col(1).setConstant(-1.0f);
  const nn::Matrix p0 = softmax(q.predict(s)), p1 = softmax(q.predict(paad_q_perturb(q, s, toward0, eps, {})));
  for (Eigen::Index i = 0; i < s.rows(); ++i) EXPECT_GT(p1(i, 0), p0(i, 0)) << i;
  // The observation range.
  const nn::Matrix clipped = paad_q_perturb(q, s, a, 0.5, {}, std::make_pair(-0.2f, 0.2f));
  EXPECT_GE(clipped.minCoeff(), -0.2f);
  EXPECT_LE(clipped.maxCoeff(), 0.2f);
  EXPECT_THROW(paad_q_perturb(q, s, normal_matrix(64, 3, 1), eps, {}), std::invalid_argument);
}

// Attack paad on a Q policy: the director's outputs are checked against the victim's actions,
// and the attack is the Atari actor on the director's mean.
TEST(PaadQ, TheAttackServesTheDirectorOnAQPolicy) {
  const nn::Network q = small_victim(6, 3, 29);
  const nn::Network director = small_victim(6, 2, 30), wrong = small_victim(6, 3, 31);
  const nn::Matrix s = normal_matrix(5, 6, 32, 0.5);
  const std::unique_ptr<Attack> paad = make_attack("paad");
  Victim v;
  v.q_policy = &q;
  v.director = &wrong;
  Rng rng(33);
  try {
    paad->perturb(s, 0.1, v, rng);
    ADD_FAILURE() << "a director of 3 outputs accepted for 3 discrete actions";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("expected 6 to 2"), std::string::npos) << e.what();
  }
  v.director = &director;
  v.clip = std::make_pair(-1.0f, 1.0f);
  EXPECT_EQ(paad->perturb(s, 0.1, v, rng),
            paad_q_perturb(q, s, director.predict(s), 0.1, {}, v.clip));
}

}  // namespace
}  // namespace sa_rl::attacks
