// WocaR-PPO's parts (algorithms/wocar.h): the weight schedules, the policy-mean box (sound, and
// how the reference's differs), the worst-action search, the transitions, the config, and the
// worst-attack TD update on a two-state problem whose worst-case values are known.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "input_error.h"
#include "sa_rl/algorithms/wocar.h"
#include "sa_rl/common/error.h"
#include "sa_rl/nn/network_json.h"

namespace sa_rl::test {
namespace {

using algorithms::WocarConfig;
using algorithms::WorstQSchedule;
using nn::Matrix;

TEST(Wocar, WeightSchedulesAreTheReferences) {
  using algorithms::worst_q_weight;
  EXPECT_DOUBLE_EQ(worst_q_weight(WorstQSchedule::kConstant, 0.8, 10, 976), 0.8);
  EXPECT_DOUBLE_EQ(worst_q_weight(WorstQSchedule::kLinear, 0.8, 488, 976), 0.4);
  EXPECT_DOUBLE_EQ(worst_q_weight(WorstQSchedule::kLinear, 0.8, 0, 976), 0.0);
  // exp: (W n / T)^3, about 0.51 at the end for W = 0.8 (the spec's Walker2d figure).
  EXPECT_NEAR(worst_q_weight(WorstQSchedule::kExp, 0.8, 976, 976), 0.512, 1e-12);
  EXPECT_NEAR(worst_q_weight(WorstQSchedule::kExp, 0.8, 488, 976), 0.064, 1e-12);
  EXPECT_DOUBLE_EQ(worst_q_weight(WorstQSchedule::kStage, 0.8, 487, 976), 0.0);
  EXPECT_DOUBLE_EQ(worst_q_weight(WorstQSchedule::kStage, 0.8, 488, 976), 0.8);
  // stage-linear: up to S = (W / 0.8) T linearly, then W.
  EXPECT_DOUBLE_EQ(worst_q_weight(WorstQSchedule::kStageLinear, 0.4, 244, 976), 0.2);
  EXPECT_DOUBLE_EQ(worst_q_weight(WorstQSchedule::kStageLinear, 0.4, 900, 976), 0.4);
  // Capped at 1.
  EXPECT_DOUBLE_EQ(worst_q_weight(WorstQSchedule::kConstant, 3.0, 1, 976), 1.0);
}

nn::Network random_policy(int obs, int act, uint64_t seed) {
  nn::Network n = nn::Network::mlp(obs, {64, 64}, act, nn::Activation::kTanh,
                                   nn::Activation::kIdentity);
  Rng rng(seed);
  n.initialize_orthogonal(rng, std::sqrt(2.0), 1.0);
  return n;
}

Matrix normal_states(int rows, int cols, uint64_t seed) {
  Rng rng(seed);
  Matrix m(rows, cols);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) m(r, c) = static_cast<float>(rng.normal());
  return m;
}

// Every mean of a state in the ball is in the box; the reference's box (tanh on the input, no
// activations between the layers) is not a bound: it misses some of the clean means themselves
// (on the reference's trained checkpoints, about half of them: wocar_reference.md).
TEST(Wocar, MeanBoxIsSoundAndTheReferencesIsNot) {
  const nn::Network mean = random_policy(11, 3, 5);
  const Matrix states = normal_states(40, 11, 6);
  for (const double eps : {0.01, 0.1}) {
    SCOPED_TRACE(eps);
    const auto [lower, upper] = algorithms::mean_box(mean, states, eps);
    Rng rng(7);
    for (int k = 0; k < 200; ++k) {
      Matrix perturbed = states;
      for (int r = 0; r < perturbed.rows(); ++r)
        for (int c = 0; c < perturbed.cols(); ++c)
          perturbed(r, c) += static_cast<float>(k % 2 == 0 ? rng.uniform(-eps, eps)
                                                           : (rng.uniform() < 0.5 ? -eps : eps));
      const Matrix mu = mean.predict(perturbed);
      ASSERT_TRUE((mu.array() >= lower.array() - 1e-5f).all());
      ASSERT_TRUE((mu.array() <= upper.array() + 1e-5f).all());
    }
  }
  const Matrix mu = mean.predict(states);
  const auto [rl, ru] = algorithms::reference_style_mean_box(mean, states, 0.01);
  const double inside =
      ((mu.array() >= rl.array()) && (mu.array() <= ru.array())).cast<double>().mean();
  EXPECT_LT(inside, 1.0) << "the reference's box held every clean mean";
  const auto [ol, ou] = algorithms::mean_box(mean, states, 0.01);
  EXPECT_TRUE(((mu.array() >= ol.array()) && (mu.array() <= ou.array())).all());
}

// The two boxes on a shipped agent (SA-PPO (SGLD) Hopper-v3 seed 2, 1000 normalized states drawn
// from N(0, 1) as the spec measured the reference's checkpoints, eps 0.01): the figures of
// docs/graph.md "WocaR-PPO", printed; ours holds every mean of sampled states of the ball.
TEST(Wocar, BothBoxesOnTheShippedHopperAgent) {
  const nn::NetworkFile f = nn::load_network_file(std::string(SA_RL_SOURCE_DIR) +
                                                  "/models/agents/sa_ppo_sgld_hopper_seed2/policy.json");
  const Matrix states = normal_states(1000, f.network.input_size(), 31);
  const Matrix mu = f.network.predict(states);
  const auto [ol, ou] = algorithms::mean_box(f.network, states, 0.01);
  const auto [rl, ru] = algorithms::reference_style_mean_box(f.network, states, 0.01);
  auto inside = [&](const Matrix& l, const Matrix& u) {
    return ((mu.array() >= l.array()) && (mu.array() <= u.array())).cast<double>().mean();
  };
  const double ours_width = (ou - ol).mean(), reference_width = (ru - rl).mean();
  const double reference_offset = (((rl + ru) / 2.0f) - mu).cwiseAbs().mean();
  const double ours_offset = (((ol + ou) / 2.0f) - mu).cwiseAbs().mean();
  std::printf(
      "clean means inside: ours %.3f, the reference's %.3f; mean width: ours %.3f, the "
      "reference's %.3f; mean |midpoint - mean|: ours %.4f, the reference's %.3f\n",
      inside(ol, ou), inside(rl, ru), ours_width, reference_width, ours_offset, reference_offset);
  EXPECT_EQ(inside(ol, ou), 1.0);
  EXPECT_LT(inside(rl, ru), 1.0);
  EXPECT_GT(reference_offset, 10 * ours_offset);
}

// A linear Q: the worst action is the box's corner that minimizes it, reached exactly.
TEST(Wocar, WorstActionOfALinearQIsTheBoxCorner) {
  const nn::Network mean = random_policy(3, 2, 8);
  nn::Network q = nn::Network::mlp(5, {}, 1, nn::Activation::kIdentity, nn::Activation::kIdentity);
  // Q = s . (1, 1, 1) + a . (2, -3) + 0.5
  q.set_parameters({1, 1, 1, 2, -3, 0.5f});
  const Matrix states = normal_states(10, 3, 9);
  const auto [lower, upper] = algorithms::mean_box(mean, states, 0.05);
  const Matrix worst = algorithms::worst_actions(q, mean, states, 0.05, 50);
  for (int r = 0; r < states.rows(); ++r) {
    EXPECT_NEAR(worst(r, 0), lower(r, 0), 1e-5);
    EXPECT_NEAR(worst(r, 1), upper(r, 1), 1e-5);
  }
}

// A nonlinear Q: the search's action (the reference's: signed steps of a fixed size, no
// restarts) is in the box, no worse than the mean action, and below 95% of sampled actions.
TEST(Wocar, WorstActionBeatsSampledActionsInTheBox) {
  const nn::Network mean = random_policy(4, 2, 10);
  nn::Network q = random_policy(6, 1, 11);
  const Matrix states = normal_states(20, 4, 12);
  const double eps = 0.2;
  const auto [lower, upper] = algorithms::mean_box(mean, states, eps);
  const Matrix worst = algorithms::worst_actions(q, mean, states, eps, 50);
  ASSERT_TRUE((worst.array() >= lower.array() - 1e-6f).all());
  ASSERT_TRUE((worst.array() <= upper.array() + 1e-6f).all());
  Matrix input(states.rows(), 6);
  input.leftCols(4) = states;
  input.rightCols(2) = worst;
  const Matrix q_worst = q.predict(input);
  input.rightCols(2) = mean.predict(states);
  const Matrix q_mean = q.predict(input);
  Rng rng(13);
  int below = 0, total = 0;
  for (int k = 0; k < 200; ++k) {
    Matrix a(states.rows(), 2);
    for (int r = 0; r < a.rows(); ++r)
      for (int c = 0; c < 2; ++c) a(r, c) = static_cast<float>(rng.uniform(lower(r, c), upper(r, c)));
    input.rightCols(2) = a;
    const Matrix qa = q.predict(input);
    for (int r = 0; r < a.rows(); ++r, ++total) below += q_worst(r, 0) <= qa(r, 0) + 1e-6f;
  }
  EXPECT_GT(static_cast<double>(below) / total, 0.95);
  EXPECT_TRUE((q_worst.array() <= q_mean.array() + 1e-6f).all());
}

TEST(Wocar, TransitionsPairEachStepWithTheNextOfItsCopy) {
  // Two chunks of 2 and 1 steps on 2 copies; observation (t, i) = 10 t + i.
  auto chunk = [](int first_step, int steps) {
    algorithms::StepChunk c;
    c.steps = steps;
    c.envs = 2;
    const int rows = steps * 2;
    c.observations.resize(rows, 1);
    c.actions.resize(rows, 1);
    c.rewards.resize(rows, 1);
    c.terminated.assign(rows, 0);
    c.truncated.assign(rows, 0);
    for (int t = 0; t < steps; ++t)
      for (int i = 0; i < 2; ++i) {
        const int r = t * 2 + i;
        c.observations(r, 0) = static_cast<float>(10 * (first_step + t) + i);
        c.actions(r, 0) = -c.observations(r, 0);
        c.rewards(r, 0) = 100.0f * (i == 0 ? 1 : -1);
      }
    return c;
  };
  algorithms::StepChunk a = chunk(0, 2), b = chunk(2, 1);
  a.terminated[3] = 1;  // copy 1's episode ends at step 1
  b.truncated[0] = 1;   // copy 0's at step 2 (not a step of the transitions: the last)
  const algorithms::WorstQTransitions t = algorithms::worst_q_transitions({&a, &b}, 10.0);
  ASSERT_EQ(t.size(), 4);
  const float expected_state[] = {0, 1, 10, 11}, expected_next[] = {10, 11, 20, 21};
  for (int r = 0; r < 4; ++r) {
    EXPECT_EQ(t.states(r, 0), expected_state[r]);
    EXPECT_EQ(t.next_states(r, 0), expected_next[r]);  // across the chunk boundary too
    EXPECT_EQ(t.actions(r, 0), -expected_state[r]);
    EXPECT_EQ(t.rewards(r, 0), r % 2 == 0 ? 10.0f : -10.0f);  // clipped
  }
  EXPECT_EQ(t.not_done(0, 0), 1.0f);
  EXPECT_EQ(t.not_done(3, 0), 0.0f);  // copy 1 ended at step 1
}

TEST(Wocar, ConfigReadsItsKeysAndPposAndNamesBadOnes) {
  const WocarConfig c = WocarConfig::from_config(ConfigNode::from_string(
      "q_lr: 0.001\nweight_schedule: exp\nq_weight: 0.5\nregularizer: sgld\nkappa: 0.1\n"
      "robust_eps: 0.05\ntau: 0.01\nworst_eps: 0.02\nworst_steps: 20\n",
      "w.yaml"));
  EXPECT_DOUBLE_EQ(c.q_lr, 0.001);
  EXPECT_EQ(c.weight_schedule, WorstQSchedule::kExp);
  EXPECT_DOUBLE_EQ(c.q_weight, 0.5);
  EXPECT_EQ(c.regularizer, algorithms::Regularizer::kSgld);
  EXPECT_DOUBLE_EQ(c.robust_eps, 0.05);
  EXPECT_DOUBLE_EQ(c.tau, 0.01);
  EXPECT_EQ(c.worst_steps, 20);
  const std::string unknown = input_error_of(
      [] { WocarConfig::from_config(ConfigNode::from_string("q_lrr: 1\n", "w.yaml")); });
  EXPECT_NE(unknown.find("q_lrr"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("q_lr"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("steps_per_iteration"), std::string::npos) << unknown;
  const std::string schedule = input_error_of([] {
    WocarConfig::from_config(ConfigNode::from_string("weight_schedule: cubic\n", "w.yaml"));
  });
  EXPECT_NE(schedule.find("stage-linear"), std::string::npos) << schedule;
}

// Two states: s0 steps to s1 (not done), s1 ends the episode; the reward is the action. The
// worst-attack values are Q(s1, a) = a and Q(s0, a) = a + gamma * min over the policy's box at
// s1 of a' = a + gamma * lb(s1): the TD update learns both.
TEST(Wocar, WorstQLearnsTheWorstCaseValueOfATwoStepProblem) {
  WocarConfig c;
  c.q_epochs = 10;
  c.minibatches = 8;
  c.q_lr = 3e-3;
  c.tau = 0.05;
  c.anneal_lr = false;
  c.gamma = 0.9;
  c.worst_eps = 0.1;
  c.worst_steps = 30;
  const nn::Network mean = random_policy(2, 1, 21);
  algorithms::WorstQLearner learner(2, 1, c, 22);
  const Matrix s0 = (Matrix(1, 2) << 0.5f, -0.5f).finished();
  const Matrix s1 = (Matrix(1, 2) << -0.3f, 0.8f).finished();
  const float lb1 = algorithms::mean_box(mean, s1, c.worst_eps).first(0, 0);
  const int n = 256;
  algorithms::WorstQTransitions data;
  data.states.resize(n, 2);
  data.next_states.resize(n, 2);
  data.actions.resize(n, 1);
  data.rewards.resize(n, 1);
  data.not_done.resize(n, 1);
  Rng rng(23);
  for (int r = 0; r < n; ++r) {
    const bool first = r % 2 == 0;
    data.states.row(r) = first ? s0 : s1;
    data.next_states.row(r) = first ? s1 : s0;
    data.actions(r, 0) = static_cast<float>(rng.uniform(-1.5, 1.5));
    data.rewards(r, 0) = data.actions(r, 0);
    data.not_done(r, 0) = first ? 1.0f : 0.0f;
  }
  for (int k = 0; k < 40; ++k) learner.update(data, mean, 0.0);
  double worst_error = 0;
  for (float a = -1.0f; a <= 1.0f; a += 0.25f) {
    const Matrix action = (Matrix(1, 1) << a).finished();
    const double q0 = learner.target_values(s0, action)(0, 0);
    const double q1 = learner.target_values(s1, action)(0, 0);
    worst_error = std::max({worst_error, std::abs(q1 - a), std::abs(q0 - (a + c.gamma * lb1))});
  }
  EXPECT_LT(worst_error, 0.1) << "lb(s1) = " << lb1;
}

}  // namespace
}  // namespace sa_rl::test
