// PPO on sequences (algorithms/recurrent_ppo.h): the cut into sequences; the loss the same for
// every history length (truncation changes gradients, not values) and equal to the steps run one
// by one; its gradient against central differences without truncation; with a history of 1 the
// gradient of one PPO step per row from the state carried to it; refusals; and a memory task
// with a known answer that only a policy with memory solves. The actors' side: the collector
// carrying each copy's state across steps and chunks and resetting it at episode ends, and the
// learner's batch from its chunks reproducing the log-probabilities the actor acted with. The
// SA regularizer on sequences: its search inside the ball, its gradients, its effect.

#include <gtest/gtest.h>

#include <cmath>

#include "input_error.h"
#include "sa_rl/algorithms/collectors.h"
#include "sa_rl/algorithms/recurrent_ppo.h"
#include "sa_rl/common/error.h"
#include "sa_rl/nn/distributions.h"

namespace sa_rl::algorithms {
namespace {

using nn::LstmState;
using nn::Matrix;
using nn::Tape;

Matrix random(Rng& rng, int rows, int cols, double scale = 1.0) {
  Matrix m(rows, cols);
  for (int i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(rng.uniform(-scale, scale));
  return m;
}

// Two env copies, rows step-major (row = 2 t + copy): copy 0 continues an episode for two steps
// and starts one at step 2; copy 1 continues one for all four steps.
TEST(Sequences, CutPerStreamWhereEpisodesStart) {
  const Sequences s({0, 1, 0, 1, 0, 1, 0, 1}, {0, 0, 0, 0, 1, 0, 0, 0});
  ASSERT_EQ(s.count(), 3);
  EXPECT_EQ(s.length(), 4);
  EXPECT_EQ(s.rows(), 8);
  EXPECT_EQ(s.length_of(0), 2);  // copy 0, rows 0 and 2, continuing
  EXPECT_EQ(s.length_of(1), 4);  // copy 1
  EXPECT_EQ(s.length_of(2), 2);  // copy 0 from row 4, fresh
  EXPECT_FALSE(s.fresh(0));
  EXPECT_FALSE(s.fresh(1));
  EXPECT_TRUE(s.fresh(2));
  EXPECT_EQ(s.stream_of(2), 0);
  EXPECT_EQ(s.row(1, 0), 2);
  EXPECT_EQ(s.row(2, 0), -1);
  EXPECT_EQ(s.row(3, 1), 7);
  EXPECT_EQ(s.row(1, 2), 6);
  EXPECT_EQ(s.row(9, 1), -1);
  Matrix m(8, 1);
  for (int r = 0; r < 8; ++r) m(r, 0) = static_cast<float>(10 + r);
  const Matrix at2 = s.at(m, 2), mask2 = s.mask(2);
  EXPECT_EQ(at2(0, 0), 0.0f);
  EXPECT_EQ(at2(1, 0), 15.0f);
  EXPECT_EQ(at2(2, 0), 0.0f);
  EXPECT_EQ(mask2(0, 0), 0.0f);
  EXPECT_EQ(mask2(1, 0), 1.0f);
  EXPECT_THROW(Sequences({0, 1}, {0}), std::invalid_argument);
  EXPECT_THROW(Sequences({-1}, {1}), std::invalid_argument);
}

PpoConfig small_config() {
  PpoConfig c;
  c.hidden = {6, 5};
  c.epochs = 3;
  c.minibatches = 1;
  c.entropy_coeff = 0.01;
  return c;
}

// A batch of 3 copies x 7 steps with episode starts here and there, actions drawn around the
// policy's, random advantages and returns, and random stored states for continuing sequences.
SequenceBatch random_batch(const PpoSequenceLearner& learner, Rng& rng, int obs = 4, int act = 2) {
  const int copies = 3, steps = 7, n = copies * steps;
  std::vector<int> stream(n);
  std::vector<uint8_t> start(n, 0);
  for (int r = 0; r < n; ++r) stream[static_cast<size_t>(r)] = r % copies;
  start[3 * 2 + 0] = 1;
  start[3 * 5 + 1] = 1;
  start[3 * 0 + 2] = 1;
  SequenceBatch b;
  b.sequences = Sequences(stream, start);
  b.steps.observations = random(rng, n, obs);
  b.steps.actions = random(rng, n, act);
  b.steps.advantages = random(rng, n, 1);
  b.steps.returns = random(rng, n, 1);
  b.steps.values = random(rng, n, 1);
  const int h = learner.policy().mean.hidden_size(), k = b.sequences.count();
  b.policy_state = {random(rng, k, h, 0.5), random(rng, k, h, 0.5)};
  b.value_state = {random(rng, k, h, 0.5), random(rng, k, h, 0.5)};
  for (int s = 0; s < k; ++s)
    if (b.sequences.fresh(s)) {
      for (auto* m : {&b.policy_state.h, &b.policy_state.c, &b.value_state.h, &b.value_state.c})
        m->row(s).setZero();
    }
  // Old log-probabilities of either sign around 0 (the policy's are near -1.8): ratios
  // clipped on both sides and unclipped.
  b.steps.log_probs = random(rng, n, 1, 2.5);
  return b;
}

// The steps one by one, each sequence from its state: the surrogate and entropy of the batch.
double loss_step_by_step(const PpoSequenceLearner& learner, const SequenceBatch& b,
                         const Matrix& adv) {
  const RecurrentGaussianPolicy& p = learner.policy();
  const Matrix ls = Eigen::Map<const Matrix>(p.log_std.data(), 1,
                                             static_cast<Eigen::Index>(p.log_std.size()));
  const double clip = learner.config().clip;
  double total = 0;
  for (int s = 0; s < b.sequences.count(); ++s) {
    LstmState<float> st{b.policy_state.h.row(s), b.policy_state.c.row(s)};
    for (int t = 0; t < b.sequences.length_of(s); ++t) {
      const int r = b.sequences.row(t, s);
      const Matrix mu = p.mean.predict_step(b.steps.observations.row(r), st);
      Tape<float> tape(false);
      const double lp = nn::gaussian_log_prob(tape.constant(mu), tape.constant(ls),
                                              tape.constant(Matrix(b.steps.actions.row(r))))
                            .value()(0, 0);
      const double ratio = std::exp(lp - b.steps.log_probs(r, 0)), a = adv(r, 0);
      total -= std::min(ratio * a, std::clamp(ratio, 1 - clip, 1 + clip) * a);
    }
  }
  Tape<float> tape(false);
  const double entropy = nn::gaussian_entropy(tape.constant(ls)).value()(0, 0);
  return total / b.sequences.rows() - learner.config().entropy_coeff * entropy;
}

TEST(PpoSequenceLearner, LossIsTheStepsInTurnForEveryHistoryLength) {
  Rng rng(7);
  std::vector<double> losses;
  for (int history : {1, 2, 3, 100}) {
    PpoSequenceLearner learner(4, 2, small_config(), history, 11);
    Rng draws(5);
    const SequenceBatch b = random_batch(learner, draws);
    const double loss = learner.policy_loss(b, b.steps.advantages, nullptr, nullptr);
    EXPECT_NEAR(loss, loss_step_by_step(learner, b, b.steps.advantages), 1e-5) << history;
    losses.push_back(loss);
  }
  for (double l : losses) EXPECT_NEAR(l, losses.front(), 1e-5);
  PpoSequenceLearner learner(4, 2, small_config(), 2, 11);
  Rng draws(5);
  const SequenceBatch b = random_batch(learner, draws);
  EXPECT_GT(learner.value_loss(b, nullptr), 0.0);
}

// Without truncation (history >= the longest sequence) the gradient is the loss's: central
// differences of every parameter (float: steps of 1e-2 relative to 1e-3 tolerance).
TEST(PpoSequenceLearner, GradientsAgainstCentralDifferences) {
  PpoSequenceLearner learner(4, 2, small_config(), 100, 12);
  Rng draws(6);
  const SequenceBatch b = random_batch(learner, draws);
  nn::RecurrentNetwork::Gradients g = learner.policy().mean.zero_gradients();
  std::vector<float> lg(2, 0.0f);
  learner.policy_loss(b, b.steps.advantages, &g, &lg);
  nn::RecurrentNetwork::Gradients vg = learner.value_function().zero_gradients();
  learner.value_loss(b, &vg);

  const float h = 2e-3f;
  int checked = 0;
  const auto compare = [&](auto mutate, float analytic, bool value, const std::string& what) {
    PpoSequenceLearner up = learner, down = learner;
    RecurrentGaussianPolicy pu = up.policy(), pd = down.policy();
    nn::RecurrentNetwork vu = up.value_function(), vd = down.value_function();
    mutate(pu, vu, h);
    mutate(pd, vd, -h);
    up.restore(pu, vu);
    down.restore(pd, vd);
    const double numeric =
        value ? (up.value_loss(b, nullptr) - down.value_loss(b, nullptr)) / (2 * h)
              : (up.policy_loss(b, b.steps.advantages, nullptr, nullptr) -
                 down.policy_loss(b, b.steps.advantages, nullptr, nullptr)) /
                    (2 * h);
    EXPECT_NEAR(analytic, numeric, 2e-3 + 2e-2 * std::abs(numeric)) << what;
    ++checked;
  };
  using Policy = RecurrentGaussianPolicy;
  using Net = nn::RecurrentNetwork;
  for (size_t k = 0; k < g.embedding.size(); k += 3)
    compare([k](Policy& p, Net&, float d) { p.mean.embedding().parameters()[k] += d; },
            g.embedding[k], false, "embedding " + std::to_string(k));
  for (size_t k = 0; k < g.lstm.size(); k += 7)
    compare([k](Policy& p, Net&, float d) { p.mean.lstm().parameters()[k] += d; }, g.lstm[k],
            false, "lstm " + std::to_string(k));
  for (size_t k = 0; k < g.output.size(); ++k)
    compare([k](Policy& p, Net&, float d) { p.mean.output().parameters()[k] += d; }, g.output[k],
            false, "output " + std::to_string(k));
  for (size_t k = 0; k < lg.size(); ++k)
    compare([k](Policy& p, Net&, float d) { p.log_std[k] += d; }, lg[k], false,
            "log_std " + std::to_string(k));
  for (size_t k = 0; k < vg.lstm.size(); k += 11)
    compare([k](Policy&, Net& v, float d) { v.lstm().parameters()[k] += d; }, vg.lstm[k], true,
            "value lstm " + std::to_string(k));
  for (size_t k = 0; k < vg.embedding.size(); k += 5)
    compare([k](Policy&, Net& v, float d) { v.embedding().parameters()[k] += d; },
            vg.embedding[k], true, "value embedding " + std::to_string(k));
  EXPECT_GT(checked, 40);
}

// A history of 1 is PPO on single steps, each from the state the sequence carried to it: the
// gradient equals the sum over steps of the gradients of one-step batches (each weighted by its
// share of the rows), and differs from the untruncated one.
TEST(PpoSequenceLearner, HistoryOfOneIsPpoOnStepsFromTheirCarriedStates) {
  PpoSequenceLearner one(4, 2, small_config(), 1, 13);
  PpoSequenceLearner full(4, 2, small_config(), 100, 13);
  Rng draws(8);
  const SequenceBatch b = random_batch(one, draws);
  nn::RecurrentNetwork::Gradients g1 = one.policy().mean.zero_gradients(), gf = g1;
  std::vector<float> unused(2);
  one.policy_loss(b, b.steps.advantages, &g1, &unused);
  full.policy_loss(b, b.steps.advantages, &gf, &unused);

  nn::RecurrentNetwork::Gradients sum = one.policy().mean.zero_gradients();
  const int k = b.sequences.count(), h = one.policy().mean.hidden_size();
  LstmState<float> carried = b.policy_state;
  for (int t = 0; t < b.sequences.length(); ++t) {
    // Step t alone: one row per sequence that has it, from the state carried to it.
    std::vector<int> alive;
    for (int s = 0; s < k; ++s)
      if (b.sequences.row(t, s) >= 0) alive.push_back(s);
    SequenceBatch step;
    const int m = static_cast<int>(alive.size());
    step.sequences = Sequences(std::vector<int>(alive.begin(), alive.end()),
                               std::vector<uint8_t>(static_cast<size_t>(m), 0));
    const auto pick = [&](const Matrix& src) {
      Matrix out(m, src.cols());
      for (int i = 0; i < m; ++i) out.row(i) = src.row(b.sequences.row(t, alive[static_cast<size_t>(i)]));
      return out;
    };
    step.steps.observations = pick(b.steps.observations);
    step.steps.actions = pick(b.steps.actions);
    step.steps.log_probs = pick(b.steps.log_probs);
    step.steps.advantages = pick(b.steps.advantages);
    step.steps.returns = pick(b.steps.returns);
    step.steps.values = pick(b.steps.values);
    step.policy_state = LstmState<float>::zeros(m, h);
    step.value_state = LstmState<float>::zeros(m, h);
    for (int i = 0; i < m; ++i) {
      step.policy_state.h.row(i) = carried.h.row(alive[static_cast<size_t>(i)]);
      step.policy_state.c.row(i) = carried.c.row(alive[static_cast<size_t>(i)]);
    }
    nn::RecurrentNetwork::Gradients gt = one.policy().mean.zero_gradients();
    one.policy_loss(step, step.steps.advantages, &gt, nullptr);
    const float share = static_cast<float>(m) / static_cast<float>(b.sequences.rows());
    for (auto [dst, src] : {std::pair{&sum.embedding, &gt.embedding}, std::pair{&sum.lstm, &gt.lstm},
                            std::pair{&sum.output, &gt.output}})
      for (size_t i = 0; i < dst->size(); ++i) (*dst)[i] += share * (*src)[i];
    // Carry every sequence one step on (the ended ones are not read again).
    LstmState<float> next = carried;
    one.policy().mean.predict_step(b.sequences.at(b.steps.observations, t), next);
    carried = next;
  }
  double diff = 0, scale = 0, untruncated = 0;
  for (auto [a, c, f] : {std::tuple{&g1.embedding, &sum.embedding, &gf.embedding},
                         std::tuple{&g1.lstm, &sum.lstm, &gf.lstm},
                         std::tuple{&g1.output, &sum.output, &gf.output}})
    for (size_t i = 0; i < a->size(); ++i) {
      diff = std::max(diff, static_cast<double>(std::abs((*a)[i] - (*c)[i])));
      scale = std::max(scale, static_cast<double>(std::abs((*a)[i])));
      untruncated = std::max(untruncated, static_cast<double>(std::abs((*a)[i] - (*f)[i])));
    }
  EXPECT_LE(diff, 1e-5 * std::max(1.0, scale));
  EXPECT_GT(untruncated, 1e-4 * scale) << "truncation should change the gradient";
}

TEST(PpoSequenceLearner, RefusesBadSettingsAndBatches) {
  EXPECT_NE(test::input_error_of([] { PpoSequenceLearner(4, 2, small_config(), 0, 1); })
                .find("history_length"),
            std::string::npos);
  PpoConfig three = small_config();
  three.hidden = {8, 8, 8};
  EXPECT_NE(test::input_error_of([&] { PpoSequenceLearner(4, 2, three, 10, 1); }).find("hidden"),
            std::string::npos);
  PpoSequenceLearner learner(4, 2, small_config(), 10, 1);
  Rng draws(9);
  SequenceBatch b = random_batch(learner, draws);
  SequenceBatch short_state = b;
  short_state.policy_state.h = short_state.policy_state.h.topRows(1);
  EXPECT_THROW(learner.update(short_state, 0.0), std::invalid_argument);
  SequenceBatch short_actions = b;
  short_actions.steps.actions = short_actions.steps.actions.topRows(3);
  EXPECT_THROW(learner.update(short_actions, 0.0), std::invalid_argument);
}

// The known answer: an episode of 3 steps shows a cue of +-1 at its first step and zeros after;
// the reward, at the last step only, is -(a - cue)^2. A policy without memory can do no better
// than a = 0 at the last step (expected reward -1): its last observation is 0 whatever the cue,
// so its last mean is the same for both. One that remembers the cue gets ~0. PPO on sequences
// (history 3, learning rates annealed) learns to carry the cue: the last action's mean within
// 0.35 of the cue for both.
TEST(PpoSequenceLearner, LearnsToRememberACue) {
  PpoConfig c;
  c.hidden = {8, 8};
  c.epochs = 10;
  c.minibatches = 1;
  c.policy_lr = 3e-3;
  c.value_lr = 3e-3;
  c.initial_log_std = -0.5;
  c.value_clip = 0;
  PpoSequenceLearner learner(1, 1, c, 3, 21);
  Rng rng(22);
  const int episodes = 64, steps = 3;
  const auto last_mean = [&](float cue) {
    LstmState<float> st = LstmState<float>::zeros(1, 8);
    Matrix a;
    for (int t = 0; t < steps; ++t)
      a = learner.policy().mean.predict_step(Matrix::Constant(1, 1, t == 0 ? cue : 0.0f), st);
    return a(0, 0);
  };
  const int iterations = 200;  // seeds 1-5 and 21 all end within 0.05 of the cue
  EXPECT_LT(std::abs(last_mean(1.0f) - last_mean(-1.0f)), 0.1f);  // untrained: no memory yet
  for (int iteration = 0; iteration < iterations; ++iteration) {
    // Each episode is one sequence (its own stream), rows in time order per episode.
    SequenceBatch b;
    const int n = episodes * steps;
    std::vector<int> stream(n);
    std::vector<uint8_t> start(n, 0);
    b.steps.observations = Matrix::Zero(n, 1);
    b.steps.actions.resize(n, 1);
    b.steps.log_probs.resize(n, 1);
    b.steps.values.resize(n, 1);
    b.steps.returns.resize(n, 1);
    b.steps.advantages.resize(n, 1);
    for (int e = 0; e < episodes; ++e) {
      const float cue = rng.uniform(0, 1) < 0.5 ? -1.0f : 1.0f;
      LstmState<float> ps = LstmState<float>::zeros(1, 8), vs = ps;
      float reward = 0;
      for (int t = 0; t < steps; ++t) {
        const int r = e * steps + t;
        stream[static_cast<size_t>(r)] = e;
        start[static_cast<size_t>(r)] = t == 0;
        b.steps.observations(r, 0) = t == 0 ? cue : 0.0f;
        Matrix lp;
        const Matrix a = learner.policy().act(b.steps.observations.row(r), ps, false, rng, &lp);
        b.steps.actions(r, 0) = a(0, 0);
        b.steps.log_probs(r, 0) = lp(0, 0);
        b.steps.values(r, 0) =
            learner.value_function().predict_step(b.steps.observations.row(r), vs)(0, 0);
        if (t == steps - 1) reward = -(a(0, 0) - cue) * (a(0, 0) - cue);
      }
      for (int t = 0; t < steps; ++t) {  // gamma = 1: every step's return is the reward
        const int r = e * steps + t;
        b.steps.returns(r, 0) = reward;
        b.steps.advantages(r, 0) = reward - b.steps.values(r, 0);
      }
    }
    b.sequences = Sequences(stream, start);
    b.policy_state = LstmState<float>::zeros(episodes, 8);
    b.value_state = LstmState<float>::zeros(episodes, 8);
    learner.update(b, static_cast<double>(iteration) / iterations);
  }
  EXPECT_NEAR(last_mean(1.0f), 1.0f, 0.35f);
  EXPECT_NEAR(last_mean(-1.0f), -1.0f, 0.35f);
}

// Two chunks of two pendulum copies under a sampling recurrent policy: replaying each copy's
// observations one by one from the zero state, reset after each of its episodes, gives the
// chunks' log-probabilities and values, and the state the second chunk records is where the
// replay stood after the first. The learner's batch from the chunks (and from the second alone,
// which starts from the recorded states) recomputes the actor's log-probabilities exactly: the
// approximate KL is 0 and no ratio is clipped.
TEST(RecurrentCollector, CarriesAndResetsEachCopysStateAndTheLearnerReplaysIt) {
  PpoConfig c = small_config();
  c.hidden = {8, 8};
  PpoSequenceLearner learner(4, 1, c, 5, 31);
  RecurrentGaussianPolicy policy = learner.policy();
  policy.mean.initialize_reference(learner.rng(), 1.0, 1.0);  // outputs that vary with the input
  nn::RecurrentNetwork value = learner.value_function();
  value.initialize_reference(learner.rng(), 1.0, 1.0);
  learner.restore(policy, value);

  envs::VectorEnv env("InvertedPendulum-v2", 2, 5, 1);
  nn::ObservationFilter filter(4, 10.0);
  RolloutCollector collector(env, filter, 10.0);
  Rng rng(3);
  const StepChunk first = collector.collect_steps(policy, value, 30, rng);
  const StepChunk second = collector.collect_steps(policy, value, 30, rng);
  ASSERT_EQ(first.policy_h.rows(), 2);
  EXPECT_EQ(first.policy_h.cwiseAbs().maxCoeff(), 0.0f);  // the copies start their episodes

  const Matrix ls = Eigen::Map<const Matrix>(policy.log_std.data(), 1, 1);
  int resets = 0;
  for (int i = 0; i < 2; ++i) {
    LstmState<float> ps = LstmState<float>::zeros(1, 8), vs = ps;
    for (const StepChunk* chunk : {&first, &second}) {
      if (chunk == &second) {
        EXPECT_LE((chunk->policy_h.row(i) - ps.h).cwiseAbs().maxCoeff(), 1e-6f) << "copy " << i;
        EXPECT_LE((chunk->policy_c.row(i) - ps.c).cwiseAbs().maxCoeff(), 1e-6f) << "copy " << i;
        EXPECT_LE((chunk->value_h.row(i) - vs.h).cwiseAbs().maxCoeff(), 1e-6f) << "copy " << i;
      }
      for (int t = 0; t < chunk->steps; ++t) {
        const int r = t * 2 + i;
        const Matrix mu = policy.mean.predict_step(chunk->observations.row(r), ps);
        Tape<float> tape(false);
        const float lp = nn::gaussian_log_prob(tape.constant(mu), tape.constant(ls),
                                               tape.constant(Matrix(chunk->actions.row(r))))
                             .value()(0, 0);
        EXPECT_NEAR(lp, chunk->log_probs(r, 0), 1e-5f) << "copy " << i << " step " << t;
        const float v = value.predict_step(chunk->observations.row(r), vs)(0, 0);
        EXPECT_NEAR(v, chunk->values(r, 0), 1e-5f) << "copy " << i << " step " << t;
        if (chunk->terminated[static_cast<size_t>(r)] || chunk->truncated[static_cast<size_t>(r)]) {
          ps = LstmState<float>::zeros(1, 8);
          vs = ps;
          ++resets;
        }
      }
    }
  }
  EXPECT_GE(resets, 2) << "the pendulum's episodes should end within 60 steps of a random policy";

  for (const std::vector<const StepChunk*>& chunks :
       {std::vector<const StepChunk*>{&first, &second}, std::vector<const StepChunk*>{&second}}) {
    const SequenceBatch b = make_sequence_batch(chunks, 0.99, 0.95, 10.0);
    EXPECT_GT(b.sequences.count(), 2);  // cut where episodes start
    PpoStats stats;
    learner.policy_loss(b, b.steps.advantages, nullptr, nullptr, &stats);
    EXPECT_NEAR(stats.approx_kl, 0.0, 1e-6) << chunks.size() << " chunk(s)";
    EXPECT_EQ(stats.clip_fraction, 0.0) << chunks.size() << " chunk(s)";
  }
  StepChunk feed_forward = first;
  feed_forward.policy_h.resize(0, 0);
  EXPECT_THROW(make_sequence_batch({&feed_forward}, 0.99, 0.95, 10.0), std::invalid_argument);
}

// The learner's policy mean re-initialized with embedding gain 1 (the reference's 0.01 makes its
// outputs nearly constant in the input, which the regularizer's tests need to vary).
void with_unit_gain_policy(PpoSequenceLearner& learner) {
  RecurrentGaussianPolicy p = learner.policy();
  p.mean.initialize_reference(learner.rng(), 1.0, 1.0);
  learner.restore(p, learner.value_function());
}

// The search stays in the ball (and the clip), finds more divergence than random points of the
// ball, and the regularizer is 0 at the clean observations.
TEST(PpoSequenceRegularizer, TheSearchStaysInTheBallAndBeatsRandomPoints) {
  PpoConfig c = small_config();
  c.regularizer = Regularizer::kSgld;
  c.sgld_steps = 10;
  PpoSequenceLearner learner(4, 2, c, 100, 41);
  with_unit_gain_policy(learner);
  Rng draws(42);
  const SequenceBatch b = random_batch(learner, draws);
  const double eps = 0.1;
  Rng search(1);
  const Matrix worst = learner.worst_observations(b, eps, search);
  EXPECT_LE((worst - b.steps.observations).cwiseAbs().maxCoeff(), eps + 1e-6);
  EXPECT_EQ(learner.regularizer(b, b.steps.observations, nullptr, nullptr), 0.0);
  const double found = learner.regularizer(b, worst, nullptr, nullptr);
  std::vector<double> random_points;
  for (int k = 0; k < 21; ++k) {
    const Matrix at = b.steps.observations + random(draws, b.steps.observations.rows(), 4, eps);
    random_points.push_back(learner.regularizer(b, at, nullptr, nullptr));
  }
  std::sort(random_points.begin(), random_points.end());
  EXPECT_GT(found, random_points.back());
  EXPECT_GT(found, 0.0);
}

// The policy's means at every row, each sequence run step by step from its initial state on
// `obs` (rows as the batch's).
Matrix means_step_by_step(const RecurrentGaussianPolicy& p, const SequenceBatch& b, const Matrix& obs) {
  Matrix out(obs.rows(), p.mean.output_size());
  for (int s = 0; s < b.sequences.count(); ++s) {
    LstmState<float> st{b.policy_state.h.row(s), b.policy_state.c.row(s)};
    for (int t = 0; t < b.sequences.length_of(s); ++t) {
      const int r = b.sequences.row(t, s);
      out.row(r) = p.mean.predict_step(obs.row(r), st);
    }
  }
  return out;
}

// With the perturbed observations fixed, the regularizer equals its definition computed step by
// step, and its gradients match central differences of that definition with the clean means held
// (they are constants, as the reference detaches them): the policy's parameters (through the
// whole sequences) and the log std.
TEST(PpoSequenceRegularizer, GradientsAgainstCentralDifferences) {
  PpoConfig c = small_config();
  c.regularizer = Regularizer::kSgld;
  PpoSequenceLearner learner(4, 2, c, 3, 43);
  with_unit_gain_policy(learner);
  Rng draws(44);
  const SequenceBatch b = random_batch(learner, draws);
  const Matrix perturbed = b.steps.observations + random(draws, b.steps.observations.rows(), 4, 0.2);
  nn::RecurrentNetwork::Gradients g = learner.policy().mean.zero_gradients();
  std::vector<float> lg(2, 0.0f);
  const double value = learner.regularizer(b, perturbed, &g, &lg);
  const Matrix clean = means_step_by_step(learner.policy(), b, b.steps.observations);
  const auto definition = [&](const RecurrentGaussianPolicy& q) {
    const Matrix d = means_step_by_step(q, b, perturbed) - clean;
    double total = 0;
    for (Eigen::Index r = 0; r < d.rows(); ++r)
      for (Eigen::Index j = 0; j < d.cols(); ++j)
        total += d(r, j) * d(r, j) * std::exp(-2.0 * q.log_std[static_cast<size_t>(j)]);
    return total / static_cast<double>(d.rows());
  };
  EXPECT_NEAR(value, definition(learner.policy()), 1e-5 * std::max(1.0, value));
  const float h = 2e-3f;
  int checked = 0;
  const auto numeric = [&](auto mutate) {
    RecurrentGaussianPolicy pu = learner.policy(), pd = learner.policy();
    mutate(pu, h);
    mutate(pd, -h);
    ++checked;
    return (definition(pu) - definition(pd)) / (2 * h);
  };
  for (size_t k = 0; k < g.embedding.size(); k += 3) {
    const double n = numeric([k](RecurrentGaussianPolicy& q, float d) { q.mean.embedding().parameters()[k] += d; });
    EXPECT_NEAR(g.embedding[k], n, 1e-3 + 2e-2 * std::abs(n)) << "embedding " << k;
  }
  for (size_t k = 0; k < g.lstm.size(); k += 7) {
    const double n = numeric([k](RecurrentGaussianPolicy& q, float d) { q.mean.lstm().parameters()[k] += d; });
    EXPECT_NEAR(g.lstm[k], n, 1e-3 + 2e-2 * std::abs(n)) << "lstm " << k;
  }
  for (size_t k = 0; k < g.output.size(); ++k) {
    const double n = numeric([k](RecurrentGaussianPolicy& q, float d) { q.mean.output().parameters()[k] += d; });
    EXPECT_NEAR(g.output[k], n, 1e-3 + 2e-2 * std::abs(n)) << "output " << k;
  }
  for (size_t k = 0; k < lg.size(); ++k) {
    const double n = numeric([k](RecurrentGaussianPolicy& q, float d) { q.log_std[k] += d; });
    EXPECT_NEAR(lg[k], n, 1e-3 + 2e-2 * std::abs(n)) << "log_std " << k;
    EXPECT_NE(lg[k], 0.0f);
  }
  EXPECT_GT(checked, 30);
}

// Updates with kappa 10 leave the policy far less sensitive inside the ball than the same
// updates without the regularizer; convex is refused naming the key.
TEST(PpoSequenceRegularizer, ItsUpdatesSmoothThePolicy) {
  PpoConfig plain = small_config();
  plain.epochs = 10;
  plain.policy_lr = 3e-3;
  PpoConfig robust = plain;
  robust.regularizer = Regularizer::kSgld;
  robust.kappa = 10;
  robust.robust_eps = 0.2;
  robust.robust_eps_ramp = 0;
  const auto sensitivity_after = [&](const PpoConfig& c) {
    PpoSequenceLearner learner(4, 2, c, 3, 45);
    RecurrentGaussianPolicy p = learner.policy();
    Rng init(46);
    p.mean.initialize_reference(init, 1.0, 1.0);
    learner.restore(p, learner.value_function());
    Rng draws(47);
    const SequenceBatch b = random_batch(learner, draws);
    for (int k = 0; k < 5; ++k) learner.update(b, 0.0);
    Rng search(2);
    return learner.regularizer(b, learner.worst_observations(b, 0.2, search), nullptr, nullptr);
  };
  const double without = sensitivity_after(plain), with = sensitivity_after(robust);
  EXPECT_LT(with, 0.5 * without) << "with " << with << ", without " << without;
  PpoConfig convex = robust;
  convex.regularizer = Regularizer::kConvex;
  EXPECT_NE(test::input_error_of([&] { PpoSequenceLearner(4, 2, convex, 3, 1); })
                .find("regularizer: convex is not available for recurrent policies"),
            std::string::npos);
}

}  // namespace
}  // namespace sa_rl::algorithms
