#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>

#include "sa_rl/algorithms/ddpg.h"
#include "sa_rl/common/error.h"
#include "sa_rl/envs/env.h"

namespace sa_rl::algorithms {
namespace {

using Regularizer = DdpgConfig::Regularizer;

std::string error_of(const std::string& yaml) {
  try {
    DdpgConfig::from_config(ConfigNode::from_string(yaml, "ddpg.yaml"));
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(DdpgConfig, ReadsTheKeysAndRejectsBadOnesNamingThem) {
  const DdpgConfig c = DdpgConfig::from_config(ConfigNode::from_string(
      "critic_lr: 1.0e-4\nregularizer: convex\nkappa: 1000\nrobust_eps: 0.075\n"
      "state_std: [1, 2]\nhidden: [8]\nbootstrap_truncated: true\nwarmup_steps: 1e4\n",
      "ddpg.yaml"));
  EXPECT_DOUBLE_EQ(c.critic_lr, 1e-4);
  EXPECT_EQ(c.regularizer, Regularizer::kConvex);
  EXPECT_EQ(c.kappa, 1000);
  EXPECT_EQ(c.state_std, (std::vector<float>{1, 2}));
  EXPECT_EQ(c.hidden, (std::vector<int>{8}));
  EXPECT_TRUE(c.bootstrap_truncated);
  EXPECT_EQ(c.warmup_steps, 10000);
  EXPECT_DOUBLE_EQ(c.actor_lr, 1e-4);  // the defaults are the reference's
  EXPECT_EQ(c.batch_size, 64);
  EXPECT_DOUBLE_EQ(c.tau, 0.001);
  EXPECT_EQ(c.replay_capacity, 1000000);
  EXPECT_EQ(error_of("tau: 0\n"),
            "ddpg.yaml: tau: expected a number in (0.000000, 1.000000], got \"0\"");
  EXPECT_EQ(error_of("regularizer: pgd\n"),
            "ddpg.yaml: regularizer: expected none, sgld or convex, got \"pgd\"");
  EXPECT_EQ(error_of("batch_size: 2.5\n"),
            "ddpg.yaml: batch_size: expected an integer in [1, 65536], got \"2.5\"");
  EXPECT_EQ(error_of("regularizer: sgld\n"),
            "ddpg.yaml: regularizer: a regularized config needs robust_eps > 0");
  EXPECT_EQ(error_of("state_std: [1, -1]\n"),
            "ddpg.yaml: state_std[1]: expected a number in [0.000000, "
            "1000000000000000019884624838656.000000], got \"-1\"");
  EXPECT_NE(error_of("epochs: 10\n").find("ddpg.yaml: epochs: unknown key (allowed: hidden, "),
            std::string::npos);
  EXPECT_EQ(error_of("ou_theta: 300\n"), "ddpg.yaml: ou_theta: expected ou_theta * ou_dt < 2");
  // What depends on the task.
  try {
    c.check_sizes(3, 1);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "state_std: 2 values for 3 observation dimensions");
  }
  DdpgConfig regularized = c;
  regularized.state_std.clear();
  EXPECT_THROW(regularized.check_sizes(2, 1), InputError);
  EXPECT_NO_THROW(c.check_sizes(2, 1));
}

// The reference's schedule: nothing for eps_start_steps, then eps and the IBP weight ramp 0 -> 1.
// Every shipped DDPG config loads and fits its task; the SA ones carry the reference's eps and a
// measured state std of the task's size; vanilla and SA configs of a task differ only in the
// regularizer's keys.
TEST(DdpgConfig, EveryShippedConfigLoadsAndFitsItsTask) {
  namespace fs = std::filesystem;
  int vanilla = 0, regularized = 0;
  for (const char* dir : {"ddpg", "sa_ddpg_sgld", "sa_ddpg_convex"}) {
    for (const auto& f : fs::directory_iterator(fs::path(SA_RL_SOURCE_DIR) / "config" / dir)) {
      SCOPED_TRACE(f.path().string());
      const DdpgConfig c = DdpgConfig::from_config(ConfigNode::load_file(f.path().string()));
      const std::string env = f.path().stem().string();
      const auto e = envs::make_env(env);
      EXPECT_NO_THROW(c.check_sizes(e->observation_size(), e->action_size()));
      EXPECT_EQ(c.hidden, (std::vector<int>{400, 300}));
      EXPECT_EQ(c.total_steps, 2000000);
      const double critic_lr = env == "Hopper-v3" || env == "Ant-v3" ? 1e-4 : 1e-3;
      EXPECT_DOUBLE_EQ(c.critic_lr, critic_lr);
      if (std::string(dir) == "ddpg") {
        EXPECT_EQ(c.regularizer, Regularizer::kNone);
        ++vanilla;
        continue;
      }
      ++regularized;
      EXPECT_EQ(c.regularizer,
                std::string(dir) == "sa_ddpg_sgld" ? Regularizer::kSgld : Regularizer::kConvex);
      EXPECT_EQ(c.eps_start_steps, 1000000);
      EXPECT_EQ(c.eps_ramp_steps, 500000);
      const std::map<std::string, double> eps = {{"Ant-v3", 0.2},
                                                 {"Hopper-v3", 0.075},
                                                 {"InvertedPendulum-v2", 0.3},
                                                 {"Reacher-v2", 1.5},
                                                 {"Walker2d-v3", 0.05}};
      EXPECT_DOUBLE_EQ(c.robust_eps, eps.at(env));
      EXPECT_EQ(static_cast<int>(c.state_std.size()), e->observation_size());
    }
  }
  EXPECT_EQ(vanilla, 5);
  EXPECT_EQ(regularized, 10) << "SGLD and convex configs for each of the five tasks";
}

TEST(DdpgConfig, EpsAndBoundWeightSchedules) {
  DdpgConfig c;
  c.regularizer = Regularizer::kConvex;
  c.robust_eps = 0.2;
  EXPECT_EQ(c.eps_at(999999), 0.0);
  EXPECT_DOUBLE_EQ(c.eps_at(1000000), 0.0);
  EXPECT_DOUBLE_EQ(c.eps_at(1250000), 0.1);
  EXPECT_DOUBLE_EQ(c.eps_at(1500000), 0.2);
  EXPECT_DOUBLE_EQ(c.eps_at(2000000), 0.2);
  EXPECT_DOUBLE_EQ(c.ibp_weight_at(1250000), 0.5);
  EXPECT_DOUBLE_EQ(c.ibp_weight_at(1900000), 1.0);
  c.regularizer = Regularizer::kNone;
  EXPECT_EQ(c.eps_at(2000000), 0.0);  // vanilla: never
}

TEST(Ddpg, NetworksAsTheReferenceBuildsThem) {
  DdpgConfig c;
  Rng rng(1);
  const nn::Network actor = make_ddpg_actor(11, 3, c, rng);
  const nn::Network critic = make_ddpg_critic(11, 3, c, rng);
  ASSERT_EQ(actor.layers().size(), 3u);
  EXPECT_EQ(actor.layers()[0].out, 400);
  EXPECT_EQ(actor.layers()[1].out, 300);
  EXPECT_EQ(actor.layers()[0].activation, nn::Activation::kRelu);
  EXPECT_EQ(actor.layers()[2].activation, nn::Activation::kTanh);
  EXPECT_EQ(critic.input_size(), 14);
  EXPECT_EQ(critic.output_size(), 1);
  // Last layers orthogonal x 1e-3 (rows of norm 1e-3), zero bias; hidden ones PyTorch's uniform.
  for (const nn::Network* net : {&actor, &critic}) {
    const auto& tensors = net->layout().tensors;
    const nn::ParameterTensor& w = tensors[tensors.size() - 2];
    const nn::ParameterTensor& b = tensors.back();
    double norm = 0;
    for (size_t i = 0; i < 300; ++i) norm += std::pow(net->parameters()[w.offset + i], 2);
    EXPECT_NEAR(std::sqrt(norm), 1e-3, 1e-6);
    for (size_t i = 0; i < b.size; ++i) EXPECT_EQ(net->parameters()[b.offset + i], 0.0f);
    const nn::ParameterTensor& first = tensors[0];
    const double bound = 1 / std::sqrt(double(first.shape[1]));
    float biggest = 0;
    for (size_t i = 0; i < first.size; ++i)
      biggest = std::max(biggest, std::abs(net->parameters()[first.offset + i]));
    EXPECT_LE(biggest, bound);
    EXPECT_GT(biggest, 0.9 * bound);
  }
}

TEST(Ddpg, SoftUpdateMovesTheTargetByTau) {
  DdpgConfig c;
  c.hidden = {4};
  Rng rng(2);
  nn::Network target = make_ddpg_actor(3, 1, c, rng), source = make_ddpg_actor(3, 1, c, rng);
  const std::vector<float> before = target.parameters();
  soft_update(target, source, 0.25);
  for (size_t i = 0; i < before.size(); ++i)
    EXPECT_FLOAT_EQ(target.parameters()[i], 0.75f * before[i] + 0.25f * source.parameters()[i]);
}

// Transitions of the problems below: s, a uniform in [-1, 1], r = -(a - s / 2)^2 + bonus; one-step
// episodes (terminal) or a continuing chain whose s' is drawn independently of (s, a).
ReplayBuffer half_s_problem(Rng& rng, bool terminal, float bonus) {
  ReplayBuffer buffer(10000, 1, 1);
  for (int k = 0; k < 10000; ++k) {
    const float s = static_cast<float>(rng.uniform(-1, 1)),
                a = static_cast<float>(rng.uniform(-1, 1));
    const float next = terminal ? 0.0f : static_cast<float>(rng.uniform(-1, 1));
    buffer.add(&s, &a, -(a - s / 2) * (a - s / 2) + bonus, &next, terminal);
  }
  return buffer;
}

DdpgConfig small_ddpg(double tau, double gamma) {
  DdpgConfig c;
  c.hidden = {32, 32};
  c.actor_lr = 1e-3;
  c.critic_lr = 1e-3;
  c.tau = tau;
  c.gamma = gamma;
  return c;
}

// A problem with a known optimum: one-step episodes with r = -(a - s / 2)^2 over s, a in
// [-1, 1]. Q(s, a) = r, and the optimal deterministic policy is mu(s) = s / 2.
TEST(Ddpg, LearnsTheOptimumOfAOneStepProblem) {
  DdpgLearner learner(1, 1, small_ddpg(0.01, 0.99), 3);
  Rng rng(4);
  const ReplayBuffer buffer = half_s_problem(rng, true, 0.0f);
  DdpgStats stats;
  for (int u = 0; u < 4000; ++u) stats = learner.update(buffer.sample(64, rng), u);
  EXPECT_LT(stats.critic_loss, 2e-3);
  double worst = 0;
  for (float s = -0.9f; s <= 0.9f; s += 0.1f) {
    const nn::Matrix state = nn::Matrix::Constant(1, 1, s);
    worst = std::max(worst, std::abs(double(learner.actor().predict(state)(0, 0)) - s / 2));
  }
  EXPECT_LT(worst, 0.05);
}

// A continuing version: rewards r = -(a - s / 2)^2 and s' independent of (s, a), so
// Q(s, a) = r + gamma V with V = E[Q(s', mu(s'))] = 0 at the optimum: a wrong bootstrap (or a
// missing (1 - done)) moves Q's level, which the critic's value at the optimum shows.
TEST(Ddpg, BootstrapsThroughNonTerminalTransitions) {
  DdpgLearner learner(1, 1, small_ddpg(0.02, 0.5), 5);
  Rng rng(6);
  const ReplayBuffer buffer = half_s_problem(rng, false, 1.0f);
  for (int u = 0; u < 5000; ++u) learner.update(buffer.sample(64, rng), u);
  // With the +1 per step: Q at the optimum is 1 / (1 - gamma) = 2.
  nn::Matrix sa(1, 2);
  sa << 0.4f, 0.2f;
  EXPECT_NEAR(learner.critic().predict(sa)(0, 0), 2.0, 0.1);
}

nn::Network smooth_actor(int obs, int act, uint64_t seed,
                         nn::Activation hidden = nn::Activation::kTanh) {
  Rng rng(seed);
  nn::Network n = nn::Network::mlp(obs, {16, 16}, act, hidden, nn::Activation::kTanh);
  n.initialize_orthogonal(rng, 1.5, 1.5);
  return n;
}

DdpgConfig regularized(Regularizer which, int obs) {
  DdpgConfig c;
  c.regularizer = which;
  c.robust_eps = 0.3;
  c.kappa = 1;
  c.state_std.assign(static_cast<size_t>(obs), 0.0f);
  for (int i = 0; i < obs; ++i) c.state_std[static_cast<size_t>(i)] = 0.5f + 0.25f * i;
  return c;
}

// d R / d theta against central differences, through both the perturbed and the clean action
// (the reference detaches neither). SGLD's R is differentiated at the state its search found
// (the search is a maximizer, not part of the graph), so that state is held fixed here. The
// convex bound is piecewise smooth (a relaxation changes form where an interval's end crosses
// a kink): a parameter whose differences at h and h / 2 disagree straddles such a jump and is
// skipped, at most a few of them. The convex case runs on DDPG's own actor shape (ReLU hidden
// layers, tanh head): CROWN's tanh lines across zero use tabulated tangent points, a staircase
// in the parameters at a step of 0.01 that differences in float cannot resolve (test_bounds
// checks those gradients in double).
TEST(SaDdpg, RegularizerGradientsMatchFiniteDifferences) {
  const int obs = 4, act = 2;
  Rng data(7);
  nn::Matrix states(16, obs);
  for (Eigen::Index i = 0; i < states.size(); ++i) states.data()[i] = float(data.normal());
  for (Regularizer which : {Regularizer::kSgld, Regularizer::kConvex}) {
    const nn::Network actor = smooth_actor(
        obs, act, 8, which == Regularizer::kSgld ? nn::Activation::kTanh : nn::Activation::kRelu);
    const DdpgConfig c = regularized(which, obs);
    const char* name = which == Regularizer::kSgld ? "sgld" : "convex";
    Rng search(31);
    const nn::Matrix found =
        sa_ddpg_sgld_states(actor, states, actor.predict(states), 0.3, c, search);
    auto value = [&](const nn::Network& net, std::vector<float>* grad) {
      nn::Tape<float> t;
      nn::Var<float> clean = net.forward(t, t.constant(states), grad);
      Rng unused(1);
      nn::Var<float> r =
          which == Regularizer::kSgld
              ? sgld_action_change(t, net, found, clean, grad)
              : sa_ddpg_regularizer(t, net, states, clean, 0.3, 0.5, c, unused, grad);
      if (grad != nullptr) t.backward(r);
      return static_cast<double>(r.value()(0, 0));
    };
    std::vector<float> grad(actor.layout().total, 0.0f);
    EXPECT_GT(value(actor, &grad), 1e-4) << name;
    auto difference = [&](size_t k, float h) {
      nn::Network up = actor, down = actor;
      up.parameters()[k] += h;
      down.parameters()[k] -= h;
      return (value(up, nullptr) - value(down, nullptr)) / (2 * h);
    };
    const size_t n = grad.size();
    int checked = 0, skipped = 0;
    for (size_t k = 0; k < n; k += n / 23) {
      const double fd = difference(k, 2e-3f), half = difference(k, 1e-3f);
      if (std::abs(fd - half) > 0.05 * std::abs(half) + 1e-4) {
        ++skipped;
        continue;
      }
      EXPECT_NEAR(grad[k], half, 3e-2 * std::abs(half) + 1e-4) << name << " parameter " << k;
      ++checked;
    }
    EXPECT_LE(skipped, 2) << name;
    EXPECT_GE(checked, 20) << name;
  }
  // The composition: the regularizer's SGLD value is that of the state the search finds.
  const nn::Network actor = smooth_actor(obs, act, 8);
  const DdpgConfig c = regularized(Regularizer::kSgld, obs);
  Rng a(40), b(40);
  nn::Tape<float> t;
  nn::Var<float> clean = t.constant(actor.predict(states));
  const double composed =
      sa_ddpg_regularizer(t, actor, states, clean, 0.3, 0, c, a, nullptr).value()(0, 0);
  const nn::Matrix found = sa_ddpg_sgld_states(actor, states, clean.value(), 0.3, c, b);
  EXPECT_DOUBLE_EQ(composed, sgld_action_change(t, actor, found, clean, nullptr).value()(0, 0));
}

// SGLD finds a point of the box: its R is at most the convex upper bound, which tightens from
// IBP to CROWN-IBP; nothing before the schedule starts.
TEST(SaDdpg, SgldValueIsBelowTheConvexBound) {
  DdpgConfig c = regularized(Regularizer::kSgld, 11);
  c.hidden = {64, 64};
  DdpgLearner learner(11, 3, c, 9);
  Rng rng(10);
  nn::Matrix states(64, 11);
  for (Eigen::Index i = 0; i < states.size(); ++i) states.data()[i] = float(rng.normal());
  for (double eps : {0.01, 0.075, 0.3}) {
    const double sgld = learner.regularizer_value(states, eps, Regularizer::kSgld);
    const double crown_ibp = learner.regularizer_value(states, eps, Regularizer::kConvex, 0.0);
    const double ibp = learner.regularizer_value(states, eps, Regularizer::kConvex, 1.0);
    EXPECT_GT(sgld, 0) << eps;
    EXPECT_LE(sgld, crown_ibp * (1 + 1e-5)) << eps;
    EXPECT_LE(crown_ibp, ibp * (1 + 1e-5)) << eps;
  }
  // The update adds nothing before eps_start_steps.
  ReplayBuffer buffer(100, 11, 3);
  const float s[11] = {}, a[3] = {};
  for (int k = 0; k < 100; ++k) buffer.add(s, a, 1.0f, s, false);
  EXPECT_EQ(learner.update(buffer.sample(8, rng), 10).regularizer, 0.0);
  const DdpgStats late = learner.update(buffer.sample(8, rng), 1400000);
  EXPECT_DOUBLE_EQ(late.robust_eps, 0.3 * 0.8);
}

// kappa R pulls the action change over the box down: from the same actor, regularized updates
// end with their own R (SGLD: the change found in the box; convex: the IBP bound, the
// certificate's quantity) well below what unregularized ones reach.
TEST(SaDdpg, RegularizedUpdatesShrinkTheBound) {
  ReplayBuffer buffer(1000, 5, 2);
  Rng rng(12);
  for (int k = 0; k < 1000; ++k) {
    float s[5], a[2] = {float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1))};
    for (float& v : s) v = float(rng.normal());
    buffer.add(s, a, a[0] * s[0] - a[1] * s[1], s, true);
  }
  const nn::Matrix probe = buffer.sample(128, rng).states;
  auto train = [&](Regularizer which) {
    DdpgConfig c = regularized(which == Regularizer::kNone ? Regularizer::kSgld : which, 5);
    c.regularizer = which;
    c.hidden = {32, 32};
    c.kappa = 100;
    c.eps_start_steps = 0;
    c.eps_ramp_steps = 0;
    c.actor_lr = 1e-3;
    if (which == Regularizer::kNone) c.robust_eps = 0;
    DdpgLearner learner(5, 2, c, 11);
    Rng init(13);
    nn::Network actor =
        nn::Network::mlp(5, {32, 32}, 2, nn::Activation::kRelu, nn::Activation::kTanh);
    actor.initialize_orthogonal(init, 1.0, 1.0);
    learner.restore(actor, learner.critic(), actor, learner.target_critic());
    Rng sampling(14);
    for (int u = 0; u < 300; ++u) learner.update(buffer.sample(64, sampling), 0);
    return std::make_pair(learner.regularizer_value(probe, 0.3, Regularizer::kSgld),
                          learner.regularizer_value(probe, 0.3, Regularizer::kConvex, 1.0));
  };
  const auto vanilla = train(Regularizer::kNone);
  EXPECT_GT(vanilla.first, 1e-3);
  const auto sgld = train(Regularizer::kSgld), convex = train(Regularizer::kConvex);
  std::printf("R after 300 updates: vanilla %g / %g, sgld %g / %g, convex %g / %g (sgld / ibp)\n",
              vanilla.first, vanilla.second, sgld.first, sgld.second, convex.first, convex.second);
  EXPECT_LT(sgld.first, 0.3 * vanilla.first);
  EXPECT_LT(convex.second, 0.3 * vanilla.second);
}

// update_threads: the actor's step in shards on as many threads. DDPG and the convex
// regularizer (mid-ramp: CROWN-IBP and IBP mixed) give one thread's parameters within float
// rounding, over an uneven split too; SGLD's shards draw from streams of their own, so the run
// is reproducible (two runs, the same parameters) and close to one thread's, not equal to it.
TEST(SaDdpg, ShardedActorUpdatesMatchOneThread) {
  ReplayBuffer buffer(1000, 5, 2);
  Rng rng(21);
  for (int k = 0; k < 1000; ++k) {
    float s[5], a[2] = {float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1))};
    for (float& v : s) v = float(rng.normal());
    buffer.add(s, a, a[0] * s[0] - a[1] * s[1], s, false);
  }
  auto run = [&](Regularizer which, int threads) {
    DdpgConfig c = regularized(which == Regularizer::kNone ? Regularizer::kSgld : which, 5);
    c.regularizer = which;
    c.hidden = {32, 32};
    c.eps_start_steps = 0;
    c.eps_ramp_steps = 1000;  // mid-ramp at step 500: the convex bound mixes both methods
    if (which == Regularizer::kNone) c.robust_eps = 0;
    c.update_threads = threads;
    DdpgLearner learner(5, 2, c, 22);
    Rng sampling(23);
    for (int u = 0; u < 20; ++u) learner.update(buffer.sample(63, sampling), 500);
    return learner.actor().parameters();
  };
  auto max_difference = [](const std::vector<float>& a, const std::vector<float>& b) {
    double d = 0;
    for (size_t i = 0; i < a.size(); ++i) d = std::max(d, double(std::abs(a[i] - b[i])));
    return d;
  };
  for (const Regularizer which : {Regularizer::kNone, Regularizer::kConvex}) {
    const std::vector<float> one = run(which, 1);
    EXPECT_LT(max_difference(one, run(which, 2)), 1e-5) << regularizer_name(which);
    EXPECT_LT(max_difference(one, run(which, 3)), 1e-5) << regularizer_name(which);
  }
  const std::vector<float> sgld2 = run(Regularizer::kSgld, 2);
  EXPECT_EQ(sgld2, run(Regularizer::kSgld, 2));
  EXPECT_LT(max_difference(sgld2, run(Regularizer::kSgld, 1)), 1e-2);
}

}  // namespace
}  // namespace sa_rl::algorithms
