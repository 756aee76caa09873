#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "sa_rl/attacks/attack.h"
#include "sa_rl/attacks/ball_search.h"
#include "sa_rl/common/error.h"
#include "sa_rl/nn/network_json.h"

namespace sa_rl::attacks {
namespace {

nn::Network random_mlp(int in, int out, uint64_t seed) {
  Rng rng(seed);
  nn::Network n =
      nn::Network::mlp(in, {16, 16}, out, nn::Activation::kTanh, nn::Activation::kIdentity);
  n.initialize_orthogonal(rng, std::sqrt(2.0), 1.0);
  return n;
}

nn::Matrix random_states(int rows, int cols, uint64_t seed) {
  Rng rng(seed);
  nn::Matrix m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(rng.normal());
  return m;
}

// d(sum f)/ds by central differences against the objective's own gradient.
void expect_gradient_matches(const BallObjective& f, const nn::Matrix& s, double tol) {
  nn::Matrix grad = nn::Matrix::Zero(s.rows(), s.cols());
  f(s, &grad);
  const float h = 1e-2f;
  for (Eigen::Index i = 0; i < s.size(); ++i) {
    nn::Matrix up = s, down = s;
    up.data()[i] += h;
    down.data()[i] -= h;
    const double fd = (f(up, nullptr).sum() - f(down, nullptr).sum()) / (2.0 * h);
    EXPECT_NEAR(grad.data()[i], fd, tol * (1 + std::abs(fd))) << "entry " << i;
  }
}

// The search as first written (one full normal draw per entry, per-entry step, noise and radius),
// kept here as the specification: maximize_in_ball skips the logarithm where only a sign is
// needed, and must stay bit-identical to this.
nn::Matrix reference_search(const nn::Matrix& center, double eps, const BallObjective& objective,
                            const SgldOptions& o, Rng& rng,
                            std::optional<std::pair<float, float>> clip, const BallScale& scale) {
  nn::Matrix s = center;
  const double step = o.step_size > 0 ? o.step_size : eps / o.steps;
  const Eigen::Index dim = center.cols();
  auto unit = [&](Eigen::Index i) { return scale.empty() ? 1.0 : double(scale[i % dim]); };
  auto project = [&](Eigen::Index i) {
    const float r = static_cast<float>(eps * unit(i));
    float& v = s.data()[i];
    v = std::min(std::max(v, center.data()[i] - r), center.data()[i] + r);
    if (clip) v = std::min(std::max(v, clip->first), clip->second);
  };
  nn::Matrix grad(s.rows(), s.cols());
  for (int k = 0; k < o.steps; ++k) {
    grad.setZero();
    objective(s, &grad);
    for (Eigen::Index i = 0; i < s.size(); ++i) {
      const double h = step * unit(i);
      double noise = 0;
      if (o.beta > 0 && h > 0) {
        noise = o.noise == SgldOptions::Noise::kConstant ? std::sqrt(2.0 / h) * o.beta
                                                         : std::sqrt(2.0 * h) * o.beta / (k + 2);
      }
      const double g = grad.data()[i] + (noise > 0 ? noise * rng.normal() : 0.0);
      s.data()[i] += static_cast<float>(g > 0 ? h : (g < 0 ? -h : 0.0));
      project(i);
    }
  }
  return s;
}

TEST(BallSearch, BitIdenticalToTheReferenceSearch) {
  const nn::Network net = random_mlp(5, 3, 3);
  const nn::Matrix x = random_states(40, 5, 4);
  const nn::Matrix clean = net.predict(x);
  // beta 1e-5: the noise decides only where the gradient vanishes; 0.3 and 3: often, so the
  // exact fallback runs too.
  for (double beta : {1e-5, 0.3, 3.0}) {
    for (auto noise : {SgldOptions::Noise::kConstant, SgldOptions::Noise::kDecaying}) {
      for (bool scaled : {false, true}) {
        SgldOptions o;
        o.steps = 7;
        o.beta = beta;
        o.noise = noise;
        const BallScale scale = scaled ? BallScale{0.5f, 1.0f, 2.0f, 0.0f, 1.5f} : BallScale{};
        const auto clip = std::make_optional(std::make_pair(-1.5f, 1.5f));
        const BallObjective f = gaussian_mean_divergence(net, clean, {-0.5f, 0.0f, 0.3f});
        Rng a(11), b(11);
        const nn::Matrix ours = maximize_in_ball(x, 0.2, f, o, a, clip, scale);
        const nn::Matrix theirs = reference_search(x, 0.2, f, o, b, clip, scale);
        ASSERT_TRUE(ours == theirs) << "beta " << beta << " scaled " << scaled;
        EXPECT_EQ(a.next_u64(), b.next_u64());  // the same draws were consumed
        EXPECT_EQ(a.normal(), b.normal());      // and the same spare is pending
        // The divergence from the center's own outputs vanishes there: skipping that first
        // evaluation changes nothing.
        Rng c(11), d(11);
        const nn::Matrix evaluated = maximize_in_ball(x, 0.2, f, o, c, clip, scale);
        o.zero_gradient_at_center = true;
        ASSERT_TRUE(maximize_in_ball(x, 0.2, f, o, d, clip, scale) == evaluated);
        EXPECT_EQ(c.next_u64(), d.next_u64());
      }
    }
  }
}

TEST(BallSearch, ReachesTheCornerOfALinearObjective) {
  const nn::Matrix w = (nn::Matrix(1, 3) << 1.0f, -2.0f, 0.5f).finished();
  const BallObjective linear = [&](const nn::Matrix& s, nn::Matrix* grad) {
    if (grad != nullptr) *grad = w.replicate(s.rows(), 1);
    return nn::Matrix(s * w.transpose());
  };
  const nn::Matrix s = random_states(5, 3, 1);
  Rng rng(2);
  const nn::Matrix best = maximize_in_ball(s, 0.2, linear, SgldOptions{}, rng);
  const nn::Matrix corner = s + 0.2f * w.array().sign().matrix().replicate(5, 1);
  EXPECT_LT((best - corner).cwiseAbs().maxCoeff(), 1e-5f);
  // With a clip range the search stays inside it too.
  const nn::Matrix clipped =
      maximize_in_ball(s, 0.2, linear, SgldOptions{}, rng, std::make_pair(-0.1f, 0.1f));
  EXPECT_LE(clipped.maxCoeff(), 0.1f);
  EXPECT_GE(clipped.minCoeff(), -0.1f);
}

// A per-dimension scale stretches the ball and the steps; the reference DDPG starts (a random
// corner of one step, uniform within one step) stay inside it.
TEST(BallSearch, ScaledBallAndTheReferenceStarts) {
  const nn::Matrix w = (nn::Matrix(1, 3) << 1.0f, -2.0f, 0.5f).finished();
  const BallObjective linear = [&](const nn::Matrix& s, nn::Matrix* grad) {
    if (grad != nullptr) *grad = w.replicate(s.rows(), 1);
    return nn::Matrix(s * w.transpose());
  };
  const nn::Matrix s = random_states(7, 3, 11);
  const BallScale scale = {2.0f, 0.0f, 0.5f};
  for (auto start : {SgldOptions::Start::kCenter, SgldOptions::Start::kUniformStep,
                     SgldOptions::Start::kSignStep}) {
    SgldOptions o;
    o.steps = 6;  // from as far as one step back: 6 steps of eps / 5 reach the face
    o.step_size = 0.02;
    o.start = start;
    o.noise = SgldOptions::Noise::kDecaying;
    Rng rng(12);
    const nn::Matrix best = maximize_in_ball(s, 0.1, linear, o, rng, std::nullopt, scale);
    for (Eigen::Index r = 0; r < s.rows(); ++r) {
      EXPECT_NEAR(best(r, 0), s(r, 0) + 0.2f, 1e-5f);  // the corner of the stretched face
      EXPECT_EQ(best(r, 1), s(r, 1));                  // scale 0: never moved
      EXPECT_NEAR(best(r, 2), s(r, 2) + 0.05f, 1e-5f);
    }
  }
  // One step from the starts alone: within one (scaled) step of s, and random.
  SgldOptions none;
  none.steps = 1;
  none.start = SgldOptions::Start::kSignStep;
  const BallObjective flat = [](const nn::Matrix& x, nn::Matrix* grad) {
    if (grad != nullptr) grad->setZero();
    return nn::Matrix(nn::Matrix::Zero(x.rows(), 1));
  };
  none.beta = 0;
  Rng rng(13);
  const nn::Matrix corner = maximize_in_ball(s, 0.1, flat, none, rng, std::nullopt, scale);
  EXPECT_NEAR((corner - s).col(0).cwiseAbs().minCoeff(), 0.2f, 1e-5f);  // +-1 step exactly
  EXPECT_GT((corner - s).col(0).maxCoeff(), 0);
  EXPECT_LT((corner - s).col(0).minCoeff(), 0);
  EXPECT_THROW(maximize_in_ball(s, 0.1, flat, none, rng, std::nullopt, BallScale{1.0f}),
               InputError);
}

TEST(BallSearch, ActionDivergenceGradientMatchesFiniteDifferences) {
  Rng init(14);
  nn::Network actor =
      nn::Network::mlp(4, {16, 16}, 2, nn::Activation::kTanh, nn::Activation::kTanh);
  actor.initialize_orthogonal(init, 1.0, 1.0);
  const nn::Matrix s = random_states(6, 4, 15);
  const nn::Matrix moved = s.array() + 0.3f;
  const BallObjective f = action_divergence(actor, actor.predict(s), {0.5f, 2.0f});
  expect_gradient_matches(f, moved, 2e-2);
  // The value is the mean over dimensions of the scaled squared change.
  const nn::Matrix d = actor.predict(moved) - actor.predict(s);
  const nn::Matrix v = f(moved, nullptr);
  EXPECT_NEAR(v(0, 0), 0.5 * (std::pow(d(0, 0) / 0.5, 2) + std::pow(d(0, 1) / 2.0, 2)), 1e-5);
}

TEST(BallSearch, ObjectiveGradientsMatchFiniteDifferences) {
  const nn::Network mean = random_mlp(4, 2, 3), value = random_mlp(4, 1, 4),
                    q = random_mlp(6, 1, 5);
  const nn::Matrix s = random_states(3, 4, 6);
  const nn::Matrix s_moved = s.array() + 0.1f;
  expect_gradient_matches(gaussian_mean_divergence(mean, mean.predict(s), {-0.3f, 0.2f}), s_moved,
                          2e-2);
  expect_gradient_matches(negative_value(value), s, 2e-2);
  expect_gradient_matches(negative_q_of_policy(q, mean, s), s_moved, 2e-2);
  expect_gradient_matches(
      blend(negative_q_of_policy(q, mean, s),
            gaussian_mean_divergence(mean, mean.predict(s), {-0.3f, 0.2f}), 0.7),
      s_moved, 2e-2);
}

// A recurrent victim's step from fixed per-row states (ppo_lstm): its values are the network's
// step from those states, which it leaves as they were; the objectives' gradients through it
// match central differences; other rows than the states' are refused.
TEST(BallSearch, ObjectivesThroughARecurrentStepAtFixedStates) {
  Rng init(21);
  nn::RecurrentNetwork mean(4, 6, 5, 2), value(4, 6, 5, 1);
  mean.initialize_reference(init, 1.0, 1.0);
  value.initialize_reference(init, 1.0, 1.0);
  const nn::LstmState<float> state{random_states(3, 5, 22), random_states(3, 5, 23)};
  const ObservationMap mean_step(mean, state), value_step(value, state);
  const nn::Matrix s = random_states(3, 4, 24);
  nn::LstmState<float> copy = state;
  EXPECT_EQ(mean_step.predict(s), mean.predict_step(s, copy));
  EXPECT_EQ(mean_step.predict(s), mean_step.predict(s)) << "the state is not advanced";
  EXPECT_EQ(mean_step.input_size(), 4);
  EXPECT_EQ(mean_step.output_size(), 2);
  EXPECT_EQ(mean_step.feed_forward(), nullptr);
  const nn::Matrix s_moved = s.array() + 0.1f;
  const nn::Network q = random_mlp(6, 1, 25);
  expect_gradient_matches(gaussian_mean_divergence(mean_step, mean_step.predict(s), {-0.3f, 0.2f}),
                          s_moved, 2e-2);
  expect_gradient_matches(negative_value(value_step), s, 2e-2);
  expect_gradient_matches(negative_q_of_policy(q, mean_step, s), s_moved, 2e-2);
  // The divergence is 0 at the clean states and grows away from them.
  const BallObjective d = gaussian_mean_divergence(mean_step, mean_step.predict(s), {0.0f, 0.0f});
  EXPECT_EQ(d(s, nullptr).sum(), 0.0f);
  EXPECT_GT(d(s_moved, nullptr).sum(), 0.0f);
  EXPECT_THROW(mean_step.predict(random_states(2, 4, 26)), std::invalid_argument);
  const nn::LstmState<float> wrong{random_states(3, 4, 27), random_states(3, 4, 28)};
  EXPECT_THROW(ObservationMap(mean, wrong), std::invalid_argument);
}

// The objectives skip the tape (nn::InputGradient): their values and gradients are the tape's
// expressions', bit for bit (so are the attacks' and regularizers' results), on dense networks
// and on a conv Q network as SA-DQN's (PGD's margin and the pgd attack's cross-entropy).
using TapeExpression = std::function<nn::Var<float>(nn::Tape<float>&, nn::Var<float>)>;

void expect_equals_the_tape(const BallObjective& fast, const TapeExpression& expression,
                            const nn::Matrix& s, const std::string& what) {
  for (int pass = 0; pass < 2; ++pass) {  // the scratch buffers are reused across calls
    nn::Matrix grad = nn::Matrix::Constant(s.rows(), s.cols(), 0.5f);
    const nn::Matrix v = fast(s, &grad);
    nn::Matrix tape_grad = nn::Matrix::Constant(s.rows(), s.cols(), 0.5f);
    nn::Matrix tape_v;
    {
      nn::Tape<float> t(true);
      nn::Var<float> x = t.parameter(s.data(), s.rows(), s.cols(), tape_grad.data());
      nn::Var<float> out = expression(t, x);
      t.backward(nn::sum(out));
      tape_v = out.value();
    }
    EXPECT_EQ(v, tape_v) << what;
    EXPECT_EQ(grad, tape_grad) << what;
    EXPECT_NE(grad, nn::Matrix::Constant(s.rows(), s.cols(), 0.5f)) << what << ": no gradient";
    EXPECT_EQ(fast(s, nullptr), tape_v) << what;
  }
}

nn::Network conv_q(uint64_t seed, float gain) {
  Rng rng(seed);
  nn::Network q(3, 5, 5);
  q.conv2d(6, 3, 1, 0, nn::Activation::kRelu)
      .flatten()
      .dense(32, nn::Activation::kRelu)
      .dense(5, nn::Activation::kIdentity);
  q.initialize_uniform(rng);
  for (float& w : q.parameters()) w *= gain;  // > 1: Q gaps of a trained agent
  return q;
}

TEST(BallSearch, ObjectivesWithoutATapeEqualTheTapeExactly) {
  for (int seed = 0; seed < 5; ++seed) {
    const std::string at = "seed " + std::to_string(seed);
    const nn::Network value = random_mlp(6, 1, 20 + seed), mean = random_mlp(6, 2, 40 + seed);
    const nn::Matrix s = random_states(1 + 7 * seed, 6, 30 + seed);
    expect_equals_the_tape(
        negative_value(value),
        [&](nn::Tape<float>&, nn::Var<float> x) { return -value.forward(*x.tape, x); }, s,
        "negative_value, " + at);
    const nn::Matrix clean = mean.predict(s.array() + 0.2f);
    const std::vector<float> log_std = {-0.3f, 0.4f};
    nn::Matrix inv_var(1, 2);
    inv_var << std::exp(0.6f), std::exp(-0.8f);
    expect_equals_the_tape(
        gaussian_mean_divergence(mean, clean, log_std),
        [&](nn::Tape<float>& t, nn::Var<float> x) {
          nn::Var<float> d = mean.forward(t, x) - t.constant(clean);
          return nn::row_sum(nn::square(d) * t.constant(inv_var.replicate(x.rows(), 1)));
        },
        s, "gaussian_mean_divergence, " + at);

    const nn::Network q = conv_q(50 + seed, 3.0f);
    Rng cells(60 + seed);
    nn::Matrix image(1 + 5 * seed, q.input_size());
    for (Eigen::Index i = 0; i < image.size(); ++i)
      image.data()[i] = cells.uniform() < 0.3 ? 1.0f : 0.0f;
    std::vector<int> actions(static_cast<size_t>(image.rows()));
    for (size_t i = 0; i < actions.size(); ++i) actions[i] = static_cast<int>(i % 5);
    expect_equals_the_tape(
        greedy_margin(q, actions),
        [&](nn::Tape<float>& t, nn::Var<float> x) {
          nn::Matrix mask = nn::Matrix::Zero(x.rows(), 5);
          for (Eigen::Index i = 0; i < x.rows(); ++i) mask(i, actions[i]) = -1e30f;
          nn::Var<float> values = q.forward(t, x);
          return nn::row_max(values + t.constant(mask)) - nn::gather(values, actions);
        },
        image, "greedy_margin, " + at);
    expect_equals_the_tape(
        q_cross_entropy(q, actions),
        [&](nn::Tape<float>& t, nn::Var<float> x) {
          return -nn::gather(nn::log_softmax(q.forward(t, x)), actions);
        },
        image, "q_cross_entropy, " + at);
  }
}

TEST(BallSearch, QObjectiveGradientsMatchFiniteDifferences) {
  // The initialization's scale: float sums of Q values in the hundreds would drown the
  // differences.
  const nn::Network q = conv_q(7, 1.0f);
  Rng rng(8);
  nn::Matrix s(3, q.input_size());
  for (Eigen::Index i = 0; i < s.size(); ++i) s.data()[i] = static_cast<float>(rng.uniform());
  const std::vector<int> actions = {0, 2, 4};
  expect_gradient_matches(q_cross_entropy(q, actions), s, 2e-2);
  // The margin is piecewise linear (a max, ReLUs): at these seeded states no kink lies within
  // the difference step (one that did would fail the check, not pass it).
  expect_gradient_matches(greedy_margin(q, actions), s, 2e-2);
}

// On a trained policy (the committed pendulum checkpoint), MAD moves the action distribution
// more than random noise of the same budget, and the critic attack finds lower values.
TEST(BallSearch, MadAndCriticBeatRandomOnATrainedPolicy) {
  const std::string dir = std::string(SA_RL_SOURCE_DIR) + "/test/fixtures/ppo_pendulum";
  const nn::NetworkFile policy = nn::load_network_file(dir + "/policy.json");
  const nn::Network value = nn::load_network_file(dir + "/value.json").network;
  // Normalized states near the upright pose, as the trained policy visits them.
  const nn::Matrix states = random_states(200, 4, 7) * 0.5f;
  Victim v;
  v.policy_mean = &policy.network;
  v.log_std = policy.log_std;
  v.value = &value;
  Rng rng(8);
  const double eps = 0.1;
  const nn::Matrix rand =
      perturb_within_budget(*make_attack("random"), states, eps, v, rng).observations;
  const nn::Matrix mad =
      perturb_within_budget(*make_attack("mad"), states, eps, v, rng).observations;
  const nn::Matrix critic =
      perturb_within_budget(*make_attack("critic"), states, eps, v, rng).observations;
  const BallObjective kl =
      gaussian_mean_divergence(policy.network, policy.network.predict(states), policy.log_std);
  EXPECT_GT(kl(mad, nullptr).mean(), 2 * kl(rand, nullptr).mean());
  EXPECT_LT(value.predict(critic).mean(), value.predict(rand).mean());
  EXPECT_LT(value.predict(critic).mean(), value.predict(states).mean());
}

}  // namespace
}  // namespace sa_rl::attacks
