#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>

#include "input_error.h"
#include "sa_rl/algorithms/dqn.h"
#include "sa_rl/algorithms/off_policy.h"
#include "sa_rl/algorithms/prioritized_replay.h"
#include "sa_rl/attacks/ball_search.h"
#include "sa_rl/common/config.h"
#include "sa_rl/nn/losses.h"

namespace sa_rl::algorithms {
namespace {

using nn::Matrix;

DqnConfig small_config() {
  DqnConfig c;
  c.conv_channels = 3;
  c.hidden = 6;
  return c;
}

Matrix random_cells(Rng& rng, int rows, int cols) {
  Matrix m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = rng.uniform() < 0.3 ? 1.0f : 0.0f;
  return m;
}

// max_{j != y} Q_j - Q_y of row i of a Q matrix.
double worst_margin(const Matrix& q_values, int i, int y) {
  double worst = -1e30;
  for (int j = 0; j < q_values.cols(); ++j) {
    if (j != y) worst = std::max(worst, double(q_values(i, j) - q_values(i, y)));
  }
  return worst;
}

// Central differences of value(net) at every (n/29)th parameter against `grad`, skipping kinks
// (steps h and h/2 disagree); at least 15 must be checked. Returns how many checked were
// clearly non-zero.
int expect_gradient_matches_differences(const nn::Network& q, const std::vector<float>& grad,
                                        const std::function<double(const nn::Network&)>& value) {
  int checked = 0, nonzero = 0;
  const size_t n = grad.size();
  for (size_t k = 0; k < n; k += n / 29) {
    const auto difference = [&](float h) {
      nn::Network up = q, down = q;
      up.parameters()[k] += h;
      down.parameters()[k] -= h;
      return (value(up) - value(down)) / (2 * h);
    };
    const double fd = difference(2e-3f), half = difference(1e-3f);
    if (std::abs(fd - half) > 0.05 * std::abs(half) + 1e-4) continue;  // a kink
    EXPECT_NEAR(grad[k], half, 3e-2 * std::abs(half) + 2e-4) << "parameter " << k;
    ++checked;
    if (std::abs(half) > 1e-3) ++nonzero;
  }
  EXPECT_GT(checked, 15);
  return nonzero;
}

TEST(DuelingHead, PublishedNetworkComputesVPlusCentredA) {
  const DqnConfig c = small_config();
  DqnLearner learner(envs::ImageShape{2, 5, 5}, 50, 4, c, 3);
  const nn::Network& q = learner.q();
  // The published network is conv -> flatten -> dense(2 hidden) -> dense(4).
  ASSERT_EQ(q.layers().back().in, 2 * c.hidden);
  const std::vector<float>& train = learner.training_parameters();
  const size_t body = q.layout().tensors[q.layout().tensors.size() - 2].offset;
  const float* wv = &train[body];
  const float bv = train[body + c.hidden];
  const float* wa = &train[body + c.hidden + 1];
  const float* ba = wa + 4 * c.hidden;
  // The hidden features by a network without the last layer, recomputed by hand.
  nn::Network body_net(2, 5, 5);
  body_net.conv2d(3, 3, 1, 0, nn::Activation::kRelu)
      .flatten()
      .dense(2 * c.hidden, nn::Activation::kRelu);
  std::vector<float> p(q.parameters().begin(), q.parameters().begin() + body_net.layout().total);
  body_net.set_parameters(p);
  Rng rng(5);
  const Matrix s = random_cells(rng, 6, 50);
  const Matrix h = body_net.predict(s), out = q.predict(s);
  for (int i = 0; i < 6; ++i) {
    double v = bv, a[4], mean_a = 0;
    for (int j = 0; j < c.hidden; ++j) v += wv[j] * h(i, j);
    for (int k = 0; k < 4; ++k) {
      a[k] = ba[k];
      for (int j = 0; j < c.hidden; ++j) a[k] += wa[k * c.hidden + j] * h(i, c.hidden + j);
      mean_a += a[k] / 4;
    }
    for (int k = 0; k < 4; ++k) EXPECT_NEAR(out(i, k), v + a[k] - mean_a, 1e-5);
  }
}

TEST(DuelingHead, PullBackIsTheGradientOfTheTrainingParameters) {
  const DqnConfig c = small_config();
  Rng rng(2);
  nn::Network q = make_q_network(8, 3, c, rng);
  DuelingHead head(q);
  std::vector<float> train;
  head.pack(q, train);
  head.unpack(train, q);
  // q is now in the head's form, where pack is unpack's left inverse.
  std::vector<float> repacked;
  head.pack(q, repacked);
  ASSERT_EQ(repacked.size(), train.size());
  for (size_t k = 0; k < train.size(); ++k) EXPECT_NEAR(repacked[k], train[k], 1e-6) << k;
  Rng data(4);
  Matrix s(5, 8);
  for (Eigen::Index i = 0; i < s.size(); ++i) s.data()[i] = static_cast<float>(data.normal());
  Matrix weights(5, 3);
  for (Eigen::Index i = 0; i < weights.size(); ++i) weights.data()[i] = float(data.normal());
  // L = sum(weights * Q(s)) as a function of the training parameters.
  const auto loss = [&](const std::vector<float>& tp, std::vector<float>* tgrad) {
    nn::Network net = q;
    head.unpack(tp, net);
    std::vector<float> g(net.parameters().size(), 0.0f);
    nn::Tape<float> t;
    nn::Var<float> out = nn::sum(net.forward(t, t.constant(s), &g) * t.constant(weights));
    if (tgrad != nullptr) {
      t.backward(out);
      head.pull_back(g, *tgrad);
    }
    return static_cast<double>(out.value()(0, 0));
  };
  std::vector<float> grad;
  loss(train, &grad);
  ASSERT_EQ(grad.size(), head.size());
  int checked = 0;
  for (size_t k = 0; k < train.size(); k += 3) {
    std::vector<float> up = train, down = train;
    up[k] += 1e-3f;
    down[k] -= 1e-3f;
    const double fd = (loss(up, nullptr) - loss(down, nullptr)) / 2e-3;
    EXPECT_NEAR(grad[k], fd, 2e-2 * std::abs(fd) + 2e-3) << "training parameter " << k;
    ++checked;
  }
  EXPECT_GT(checked, 20);
  // Packing a published network gives back the same function.
  std::vector<float> again;
  head.pack(q, again);
  nn::Network copy = q;
  head.unpack(again, copy);
  EXPECT_TRUE(copy.predict(s).isApprox(q.predict(s), 1e-5f));
}

TEST(Dqn, TargetsArePlainMaxOrDoubleDqn) {
  DqnConfig c = small_config();
  c.dueling = false;
  Rng rng(1);
  nn::Network online = make_q_network(3, 2, c, rng), target = make_q_network(3, 2, c, rng);
  TransitionBatch b;
  b.next_states = Matrix::Random(4, 3);
  b.rewards = Matrix::Constant(4, 1, 0.5f);
  b.done = Matrix::Zero(4, 1);
  b.done(3, 0) = 1;
  const Matrix plain = dqn_targets(online, target, b, 0.9, false);
  const Matrix dbl = dqn_targets(online, target, b, 0.9, true);
  const Matrix tq = target.predict(b.next_states);
  const std::vector<int> a = greedy_actions(online, b.next_states);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(plain(i, 0), 0.5 + 0.9 * tq.row(i).maxCoeff(), 1e-5);
    EXPECT_NEAR(dbl(i, 0), 0.5 + 0.9 * tq(i, a[i]), 1e-5);
  }
  EXPECT_FLOAT_EQ(plain(3, 0), 0.5f);  // done: no bootstrap
}

// A 5-state chain (one-hot states), actions left/right, reward 1 for stepping right out of the
// last state (which ends the episode), gamma 0.9: Q*(s, right) = 0.9^(4 - s), Q*(s, left) =
// 0.9 Q*(max(s - 1, 0), right).
TEST(Dqn, LearnsTheOptimalQOfASmallChain) {
  DqnConfig c;
  c.hidden = 32;
  c.lr = 3e-3;
  c.adam_eps = 1e-8;
  c.gamma = 0.9;
  c.target_update = 50;
  c.batch_size = 10;
  DqnLearner learner(envs::ImageShape{}, 5, 2, c, 7);
  TransitionBatch all;
  all.states = Matrix::Zero(10, 5);
  all.next_states = Matrix::Zero(10, 5);
  all.actions.resize(10, 1);
  all.rewards = Matrix::Zero(10, 1);
  all.done = Matrix::Zero(10, 1);
  for (int s = 0; s < 5; ++s) {
    for (int a = 0; a < 2; ++a) {
      const int row = 2 * s + a;
      all.states(row, s) = 1;
      all.actions(row, 0) = static_cast<float>(a);
      const int next = a == 1 ? s + 1 : std::max(s - 1, 0);
      if (next == 5) {
        all.rewards(row, 0) = 1;
        all.done(row, 0) = 1;
        all.next_states(row, 4) = 1;  // unused
      } else {
        all.next_states(row, next) = 1;
      }
    }
  }
  for (int k = 0; k < 3000; ++k) learner.update(all, Matrix(), k);
  const Matrix q = learner.q().predict(Matrix::Identity(5, 5));
  for (int s = 0; s < 5; ++s) {
    const double right = std::pow(0.9, 4 - s);
    const double left = 0.9 * std::pow(0.9, 4 - std::max(s - 1, 0));
    EXPECT_NEAR(q(s, 1), right, 0.03) << s;
    EXPECT_NEAR(q(s, 0), left, 0.03) << s;
    EXPECT_GT(q(s, 1), q(s, 0));
  }
  EXPECT_EQ(learner.updates(), 3000);
}

// A small game in MinAtar's form: "catch" on 5x5 cells, two planes (ball, paddle). The ball
// starts in a random column of the top row and falls one row per step; the paddle (bottom row,
// starting in the middle) moves left, stays or moves right; the episode ends when the ball
// reaches the bottom row, with reward 1 if the paddle is under it. Every ball can be caught
// (at most 2 columns away, 4 moves left), so the optimal return is 1; a uniformly random policy
// catches about a third of them. DQN with prioritized replay, the conv network and the dueling
// head, as the graph runs it (epsilon-greedy behaviour, PER sampling and priority updates).
TEST(Dqn, LearnsASmallCatchGameWithPrioritizedReplay) {
  struct Catch {
    int ball_x = 0, ball_y = 0, paddle = 2;
    void reset(Rng& rng) {
      ball_x = static_cast<int>(rng.uniform_int(5));
      ball_y = 0;
      paddle = 2;
    }
    Matrix observe() const {
      Matrix o = Matrix::Zero(1, 50);
      o(0, ball_y * 5 + ball_x) = 1;
      o(0, 25 + 4 * 5 + paddle) = 1;
      return o;
    }
    // Returns the reward; sets done.
    float step(int a, bool& done) {
      paddle = std::clamp(paddle + a - 1, 0, 4);
      ++ball_y;
      done = ball_y == 4;
      return done && paddle == ball_x ? 1.0f : 0.0f;
    }
  };
  DqnConfig c;
  c.conv_channels = 4;
  c.hidden = 16;
  c.lr = 2e-3;
  c.adam_eps = 1e-8;
  c.gamma = 0.9;
  c.target_update = 100;
  DqnLearner learner(envs::ImageShape{2, 5, 5}, 50, 3, c, 11);
  ReplayBuffer buffer(5000, 50, 1);
  PrioritizedSampler per(5000, c.per_alpha);
  Rng rng(5), sample_rng(6);
  Catch game;
  game.reset(rng);
  const auto evaluate = [&](int episodes) {
    Rng eval_rng(99);
    Catch g;
    double caught = 0;
    for (int e = 0; e < episodes; ++e) {
      g.reset(eval_rng);
      bool done = false;
      while (!done) caught += g.step(greedy_actions(learner.q(), g.observe())[0], done);
    }
    return caught / episodes;
  };
  const double before = evaluate(200);
  const int steps = 8000;
  for (int t = 0; t < steps; ++t) {
    const Matrix s = game.observe();
    const double epsilon = std::max(0.05, 1.0 - t / 3000.0);
    const int a = rng.uniform() < epsilon ? static_cast<int>(rng.uniform_int(3))
                                          : greedy_actions(learner.q(), s)[0];
    bool done = false;
    const float r = game.step(a, done);
    const Matrix next = game.observe();
    const float action = static_cast<float>(a);
    per.on_insert(buffer.add(s.data(), &action, r, next.data(), done));
    if (done) game.reset(rng);
    if (t < 200) continue;
    TransitionBatch b = buffer.gather(per.sample(32, buffer.size(), sample_rng));
    const std::vector<float> w =
        per.weights(b.indices, per_beta_at(0.4, 200, steps, t), buffer.size());
    const DqnStats st = learner.update(b, Eigen::Map<const Matrix>(w.data(), 32, 1), t);
    per.update(b.indices, st.priorities);
  }
  const double after = evaluate(200);
  EXPECT_GT(after, 0.95) << "before training: " << before;
  EXPECT_LT(before, 0.7);
  // The greedy values approach the discounted catch: Q(start, best) ~ 0.9^3 for the 4-step episode.
  const Matrix q0 = learner.q().predict(game.observe());
  EXPECT_GT(q0.maxCoeff(), 0.5);
  EXPECT_LT(q0.maxCoeff(), 1.2);
}

TEST(Dqn, PrioritiesAreWeightedHuberPlusEps) {
  DqnConfig c = small_config();
  c.dueling = false;
  DqnLearner learner(envs::ImageShape{}, 3, 2, c, 1);
  TransitionBatch b;
  b.states = Matrix::Random(4, 3);
  b.next_states = Matrix::Random(4, 3);
  b.actions = Matrix::Zero(4, 1);
  b.actions(1, 0) = 1;
  b.rewards = Matrix::Constant(4, 1, 3.0f);
  b.done = Matrix::Ones(4, 1);
  Matrix w(4, 1);
  w << 1.0f, 0.5f, 0.25f, 1.0f;
  const Matrix q = learner.q().predict(b.states);
  const DqnStats stats = learner.update(b, w, 0);
  for (int i = 0; i < 4; ++i) {
    const double td = std::abs(q(i, static_cast<int>(b.actions(i, 0))) - 3.0);
    const double huber = td <= 1 ? 0.5 * td * td : td - 0.5;
    EXPECT_NEAR(stats.priorities[i], w(i, 0) * huber + c.per_eps, 1e-5);
  }
  b.actions(0, 0) = 2;  // not an action index
  EXPECT_THROW(learner.update(b, w, 0), std::invalid_argument);
  b.actions(0, 0) = 0.5f;
  EXPECT_THROW(learner.update(b, w, 0), std::invalid_argument);
}

TEST(Dqn, TargetNetworkIsCopiedEveryTargetUpdate) {
  DqnConfig c = small_config();
  c.target_update = 3;
  c.lr = 1e-2;
  DqnLearner learner(envs::ImageShape{}, 3, 2, c, 1);
  TransitionBatch b;
  b.states = Matrix::Random(4, 3);
  b.next_states = Matrix::Random(4, 3);
  b.actions = Matrix::Zero(4, 1);
  b.rewards = Matrix::Ones(4, 1);
  b.done = Matrix::Zero(4, 1);
  const std::vector<float> start = learner.target_q().parameters();
  learner.update(b, Matrix(), 0);
  learner.update(b, Matrix(), 0);
  EXPECT_EQ(learner.target_q().parameters(), start);
  learner.update(b, Matrix(), 0);
  EXPECT_EQ(learner.target_q().parameters(), learner.q().parameters());
  EXPECT_NE(learner.q().parameters(), start);
}

TEST(Dqn, SchedulesOfEpsilonRobustEpsAndBeta) {
  DqnConfig c;
  c.warmup_steps = 1000;
  c.epsilon_decay_steps = 1000;
  c.total_steps = 10000;
  c.epsilon_end = 0.1;
  c.epsilon_final = 0.0;
  EXPECT_DOUBLE_EQ(c.epsilon_at(0), 1.0);
  EXPECT_DOUBLE_EQ(c.epsilon_at(1000), 1.0);
  EXPECT_NEAR(c.epsilon_at(1500), 0.55, 1e-12);
  EXPECT_NEAR(c.epsilon_at(2000), 0.1, 1e-12);
  EXPECT_NEAR(c.epsilon_at(6000), 0.05, 1e-12);
  EXPECT_DOUBLE_EQ(c.epsilon_at(20000), 0.0);
  c.regularizer = DqnConfig::Regularizer::kConvex;
  c.robust_eps = 0.1;
  c.eps_start_steps = 1000;
  c.eps_ramp_steps = 4000;
  EXPECT_EQ(c.eps_at(1000), 0);
  double last = 0;
  for (int64_t t = 1000; t <= 6000; t += 50) {
    const double e = c.eps_at(t);
    EXPECT_GE(e, last - 1e-12);
    EXPECT_LE(e, 0.1 + 1e-12);
    // Continuous: no jump larger than the linear part's slope allows.
    EXPECT_LE(e - last, 50 * 0.1 / 3000 * 1.0001 + 1e-12);
    last = e;
  }
  EXPECT_NEAR(c.eps_at(5000), 0.1, 1e-12);
  // Slow start: a quarter into the ramp eps is (slope-matched) a small fraction of the target.
  EXPECT_LT(c.eps_at(1500), 0.002);
  EXPECT_NEAR(c.ibp_weight_at(3000), c.eps_at(3000) / 0.1, 1e-12);
  EXPECT_DOUBLE_EQ(c.beta_at(0), 0.4);
  EXPECT_NEAR(c.beta_at(5500), 0.7, 1e-12);
  EXPECT_DOUBLE_EQ(c.beta_at(10000), 1.0);
}

// Every shipped DQN config loads and builds its game's learner: MinAtar's network with the
// dueling head, the reference's PER and the 5M-step schedule.
TEST(Dqn, EveryShippedConfigLoadsAndFitsItsGame) {
  namespace fs = std::filesystem;
  int games = 0;
  for (const auto& f : fs::directory_iterator(fs::path(SA_RL_SOURCE_DIR) / "config" / "dqn")) {
    SCOPED_TRACE(f.path().string());
    const ConfigNode node = ConfigNode::load_file(f.path().string());
    const DqnConfig c = DqnConfig::from_config(node);
    std::string env = f.path().stem().string();
    env[env.find('_')] = '/';
    const auto e = envs::make_env(env);
    const auto algorithm = make_off_policy_algorithm("dqn", &node, OffPolicyTask::of(*e), 0);
    EXPECT_EQ(algorithm->name(), "dqn");
    EXPECT_TRUE(algorithm->settings().prioritized);
    const nn::Network& q = *algorithm->networks().front().second;
    EXPECT_EQ(q.input_size(), e->observation_size());
    EXPECT_EQ(q.output_size(), e->num_actions());
    EXPECT_EQ(q.layers().front().type, nn::LayerType::kConv2d);
    EXPECT_TRUE(c.dueling);
    EXPECT_FALSE(c.double_dqn);
    EXPECT_EQ(c.total_steps, 5000000);
    ++games;
  }
  EXPECT_EQ(games, 5);
}

// update_threads cuts the batch into shards whose gradients are summed: the same update as one
// thread (within float rounding) for DQN and SA-DQN convex, on the conv net with PER weights,
// including an uneven split; PGD (its starts drawn per shard) is reproducible for a seed, and
// its hinge acts on the whole batch's margin sum.
TEST(Dqn, ShardedUpdateIsTheOneThreadUpdate) {
  const envs::ImageShape shape{2, 5, 5};
  Rng data(21);
  TransitionBatch b;
  b.states = random_cells(data, 7, 50);
  b.next_states = random_cells(data, 7, 50);
  b.actions = Matrix(7, 1);
  for (int i = 0; i < 7; ++i) b.actions(i, 0) = static_cast<float>(i % 3);
  b.rewards = Matrix::Random(7, 1);
  b.done = Matrix::Zero(7, 1);
  b.done(3, 0) = 1;
  const Matrix w = Matrix::Random(7, 1).array().abs() + 0.1f;
  const auto run = [&](DqnConfig c, int threads, int updates) {
    c.update_threads = threads;
    c.lr = 1e-2;
    DqnLearner learner(shape, 50, 3, c, 5);
    std::vector<DqnStats> stats;
    for (int u = 0; u < updates; ++u) stats.push_back(learner.update(b, w, 1000));
    return std::make_pair(learner.q().parameters(), stats);
  };
  DqnConfig dqn = small_config();
  DqnConfig convex = dqn;
  convex.regularizer = DqnConfig::Regularizer::kConvex;
  convex.robust_eps = 0.2;
  convex.kappa = 0.5;
  convex.eps_start_steps = 0;
  convex.eps_ramp_steps = 2000;  // mid-ramp at 1000 steps: CROWN-IBP and IBP mixed
  for (const DqnConfig& c : {dqn, convex}) {
    const auto [p1, s1] = run(c, 1, 3);
    for (int threads : {2, 3}) {
      SCOPED_TRACE(std::to_string(threads) + " threads, regularizer " +
                   std::to_string(static_cast<int>(c.regularizer)));
      const auto [pk, sk] = run(c, threads, 3);
      ASSERT_EQ(pk.size(), p1.size());
      float worst = 0, scale = 0;
      for (size_t i = 0; i < p1.size(); ++i) {
        worst = std::max(worst, std::abs(pk[i] - p1[i]));
        scale = std::max(scale, std::abs(p1[i]));
      }
      EXPECT_LT(worst, 1e-5f * scale);
      for (int u = 0; u < 3; ++u) {
        EXPECT_NEAR(sk[u].td_loss, s1[u].td_loss, 1e-5 * (1 + std::abs(s1[u].td_loss)));
        EXPECT_NEAR(sk[u].q_mean, s1[u].q_mean, 1e-5 * (1 + std::abs(s1[u].q_mean)));
        EXPECT_NEAR(sk[u].regularizer, s1[u].regularizer, 1e-5 * (1 + std::abs(s1[u].regularizer)));
        for (int i = 0; i < 7; ++i) EXPECT_NEAR(sk[u].priorities[i], s1[u].priorities[i], 1e-5);
      }
      if (c.regularizer == DqnConfig::Regularizer::kConvex) {
        EXPECT_GT(sk[0].regularizer, -1.0);
      }
    }
  }
  DqnConfig pgd = convex;
  pgd.regularizer = DqnConfig::Regularizer::kPgd;
  pgd.eps_ramp_steps = 0;
  const auto [a, sa] = run(pgd, 2, 2);
  const auto [a2, sa2] = run(pgd, 2, 2);
  EXPECT_EQ(a, a2);
  EXPECT_EQ(sa[1].regularizer, sa2[1].regularizer);
  // The per-sample hinge in shards: each shard adds its part of the batch mean, reproducibly,
  // each sample's term at least -c w_i.
  DqnConfig per_sample = pgd;
  per_sample.pgd_hinge = DqnConfig::PgdHinge::kPerSample;
  const auto [b1, sb1] = run(per_sample, 2, 2);
  EXPECT_EQ(b1, run(per_sample, 2, 2).first);
  EXPECT_NE(b1, a);
  EXPECT_GE(sb1[0].regularizer, -pgd.hinge_c * w.mean() - 1e-6);
  EXPECT_NE(sb1[0].regularizer, 0.0);
  // With c large the hinge never clips: the regularizer is the batch's margin sum x mean weight,
  // which is negative on a batch whose greedy margins are mostly kept under attack.
  pgd.hinge_c = 1e6;
  const auto [unused, sp] = run(pgd, 2, 1);
  EXPECT_GT(sp[0].regularizer, -1e6 * w.mean());
  EXPECT_LT(sp[0].regularizer, 7 * 10.0 * w.mean());
  // A 1 x 1 hinge term changes the update: the result differs from plain DQN's.
  DqnConfig plain = pgd;
  plain.regularizer = DqnConfig::Regularizer::kNone;
  EXPECT_NE(run(plain, 2, 1).first, unused);
}

TEST(Dqn, BadConfigsAreRefusedNamingTheKey) {
  const auto error = [](const std::string& yaml) {
    return test::input_error_of(
        [&] { DqnConfig::from_config(ConfigNode::from_string(yaml, "dqn.yaml")); });
  };
  EXPECT_NE(error("lr: 0").find("lr"), std::string::npos);
  EXPECT_NE(error("regularizer: ibp").find("convex"), std::string::npos);
  EXPECT_NE(error("regularizer: convex").find("robust_eps"), std::string::npos);
  EXPECT_NE(error("per_alpah: 0.5").find("per_alpha"), std::string::npos);
  EXPECT_NE(error("update_threads: 0").find("update_threads"), std::string::npos);
  EXPECT_NE(
      error("robust_eps: 0.1\nadv_train_ratio: 0.5\nregularizer: pgd").find("adv_train_ratio"),
      std::string::npos);
  EXPECT_EQ(error("dueling: false\ndouble_dqn: true\nrobust_eps: 0.1\nregularizer: pgd"), "");
  const std::string hinge = error("pgd_hinge: sum");
  EXPECT_NE(hinge.find("pgd_hinge"), std::string::npos) << hinge;
  EXPECT_NE(hinge.find("batch_sum or per_sample"), std::string::npos) << hinge;
  EXPECT_EQ(error("robust_eps: 0.1\nregularizer: pgd\npgd_hinge: per_sample"), "");
}

// Convex: the hinge's value bounds every sampled perturbation's margin from above, and its
// parameter gradients match finite differences. PGD: the search stays in the box and in [0, 1]
// and finds margins at least as large as the clean ones.
TEST(SaDqn, ConvexRegularizerIsSoundAndItsGradientsMatchFiniteDifferences) {
  DqnConfig c = small_config();
  c.regularizer = DqnConfig::Regularizer::kConvex;
  c.robust_eps = 0.05;
  c.hinge_c = 100;  // no clipping: the value is the mean worst margin upper bound
  Rng rng(3);
  const nn::Network q = make_q_network(envs::ImageShape{2, 4, 4}, 3, c, rng);
  const Matrix states = random_cells(rng, 6, 32);
  const std::vector<int> greedy = greedy_actions(q, states);
  const auto value = [&](const nn::Network& net, std::vector<float>* grad, double ibp_weight) {
    nn::Tape<float> t;
    Rng unused(1);
    nn::Var<float> r =
        sa_dqn_regularizer(t, net, states, greedy, Matrix(), 0.05, ibp_weight, c, unused, grad);
    if (grad != nullptr) t.backward(r);
    return static_cast<double>(r.value()(0, 0));
  };
  // Soundness of the per-sample worst margin upper bound against sampled perturbations.
  for (const double ibp_weight : {0.0, 0.5, 1.0}) {
    const double bound = value(q, nullptr, ibp_weight);
    Rng sampler(9);
    double sampled = 0;
    for (int k = 0; k < 200; ++k) {
      Matrix s = states;
      for (Eigen::Index i = 0; i < s.size(); ++i) {
        s.data()[i] = std::clamp(s.data()[i] + float(sampler.uniform(-0.05, 0.05)), 0.0f, 1.0f);
      }
      const Matrix out = q.predict(s);
      double mean = 0;
      for (int i = 0; i < 6; ++i) {
        mean += worst_margin(out, i, greedy[i]) / 6;
      }
      sampled = std::max(sampled, mean);
      EXPECT_LE(mean, bound + 1e-5) << ibp_weight;
    }
  }
  // Values: at a vanishing radius the bound is the clean margin max_j (Q_j - Q_y) <= 0 (y greedy),
  // averaged; with a small hinge constant every such margin is clipped to -c.
  {
    const Matrix out = q.predict(states);
    double mean_margin = 0;
    for (int i = 0; i < 6; ++i) {
      mean_margin += worst_margin(out, i, greedy[i]) / 6;
    }
    nn::Tape<float> t;
    Rng unused(1);
    EXPECT_NEAR(sa_dqn_regularizer(t, q, states, greedy, Matrix(), 1e-7, 1.0, c, unused, nullptr)
                    .value()(0, 0),
                mean_margin, 1e-4);
    DqnConfig clipped = c;
    clipped.hinge_c = 1e-6;
    EXPECT_NEAR(
        sa_dqn_regularizer(t, q, states, greedy, Matrix(), 1e-7, 1.0, clipped, unused, nullptr)
            .value()(0, 0),
        -1e-6, 1e-9);
    // Importance weights weigh the samples.
    Matrix w = Matrix::Zero(6, 1);
    w(0, 0) = 6;
    const double first = worst_margin(out, 0, greedy[0]);
    EXPECT_NEAR(
        sa_dqn_regularizer(t, q, states, greedy, w, 1e-7, 1.0, c, unused, nullptr).value()(0, 0),
        first, 1e-4);
  }
  std::vector<float> grad(q.layout().total, 0.0f);
  value(q, &grad, 0.5);
  expect_gradient_matches_differences(
      q, grad, [&](const nn::Network& net) { return value(net, nullptr, 0.5); });
}

TEST(SaDqn, PgdRegularizerSearchesTheClippedBoxAndHinges) {
  DqnConfig c = small_config();
  c.regularizer = DqnConfig::Regularizer::kPgd;
  c.robust_eps = 0.2;
  c.pgd_steps = 5;
  c.hinge_c = 1;
  Rng rng(4);
  const nn::Network q = make_q_network(envs::ImageShape{2, 4, 4}, 3, c, rng);
  const Matrix states = random_cells(rng, 8, 32);
  const std::vector<int> greedy = greedy_actions(q, states);
  Rng search(2);
  const attacks::BallObjective margin = attacks::greedy_margin(q, greedy);
  const Matrix found = sa_dqn_pgd_states(q, states, greedy, c, search);
  EXPECT_LE((found - states).cwiseAbs().maxCoeff(), 0.2f + 1e-6f);
  EXPECT_GE(found.minCoeff(), 0.0f);
  EXPECT_LE(found.maxCoeff(), 1.0f);
  EXPECT_GT((found - states).cwiseAbs().maxCoeff(), 0.1f);  // it moved
  EXPECT_GE(margin(found, nullptr).sum(), margin(states, nullptr).sum());
  // The regularizer: the hinge on the batch sum, at least the clean sum when not clipped.
  nn::Tape<float> t;
  Rng r1(2);
  const double reg =
      sa_dqn_regularizer(t, q, states, greedy, Matrix(), 0.2, 1.0, c, r1, nullptr).value()(0, 0);
  EXPECT_GE(reg, -1.0 - 1e-6);
  EXPECT_GE(reg, std::max(-1.0, double(margin(states, nullptr).sum())) - 1e-4);
}

// The paper's per-sample hinge: mean_i w_i max(margin_i(s_adv), -c) at the search's s_adv (the
// same search as the batch-sum hinge's), so samples whose margin is below -c add nothing while
// the others are pushed; its parameter gradients match finite differences.
TEST(SaDqn, PgdPerSampleHingeWeighsEachSamplesClippedMargin) {
  DqnConfig c = small_config();
  c.regularizer = DqnConfig::Regularizer::kPgd;
  c.pgd_hinge = DqnConfig::PgdHinge::kPerSample;
  c.robust_eps = 0.1;
  c.pgd_steps = 5;
  Rng rng(6);
  const nn::Network q = make_q_network(envs::ImageShape{2, 4, 4}, 3, c, rng);
  const Matrix states = random_cells(rng, 8, 32);
  const std::vector<int> greedy = greedy_actions(q, states);
  Matrix w(8, 1);
  for (int i = 0; i < 8; ++i) w(i, 0) = 0.2f + 0.1f * static_cast<float>(i);
  const auto regularizer = [&](const nn::Network& net, const DqnConfig& config,
                               std::vector<float>* grad) {
    nn::Tape<float> t;
    Rng search(2);
    nn::Var<float> r =
        sa_dqn_regularizer(t, net, states, greedy, w, 0.1, 1.0, config, search, grad);
    if (grad != nullptr) t.backward(r);
    return static_cast<double>(r.value()(0, 0));
  };
  Rng search(2);
  const Matrix adversarial = sa_dqn_pgd_states(q, states, greedy, c, search);
  EXPECT_LE((adversarial - states).cwiseAbs().maxCoeff(), 0.1f + 1e-6f);
  const Matrix out = q.predict(adversarial);
  std::vector<double> margins;
  for (int i = 0; i < 8; ++i) {
    margins.push_back(worst_margin(out, i, greedy[i]));
  }
  // c between the margins: some samples clipped, some not.
  std::vector<double> sorted = margins;
  std::sort(sorted.begin(), sorted.end());
  c.hinge_c = -(sorted[3] + sorted[4]) / 2;
  ASSERT_GT(c.hinge_c, 0) << "the test wants margins below zero; pick another seed";
  double expected = 0, batch_sum = 0;
  for (int i = 0; i < 8; ++i) {
    expected += w(i, 0) * std::max(margins[i], -c.hinge_c) / 8;
    batch_sum += margins[i];
  }
  EXPECT_NEAR(regularizer(q, c, nullptr), expected, 1e-5);
  DqnConfig summed = c;
  summed.pgd_hinge = DqnConfig::PgdHinge::kBatchSum;
  EXPECT_NEAR(regularizer(q, summed, nullptr), std::max(batch_sum, -c.hinge_c) * w.mean(), 1e-5);
  // Gradients: the search is redone at each perturbed network from the same seed (its sign steps
  // stay put for small h; a step that flips shows as a kink and is skipped).
  std::vector<float> grad(q.layout().total, 0.0f);
  regularizer(q, c, &grad);
  EXPECT_GT(expect_gradient_matches_differences(
                q, grad, [&](const nn::Network& net) { return regularizer(net, c, nullptr); }),
            5);
}

}  // namespace
}  // namespace sa_rl::algorithms
