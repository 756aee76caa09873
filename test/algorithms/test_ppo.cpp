#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numeric>

#include "input_error.h"
#include "sa_rl/algorithms/collectors.h"
#include "sa_rl/algorithms/ppo.h"
#include "sa_rl/bounds/bounds.h"
#include "sa_rl/bounds/certificates.h"
#include "sa_rl/common/error.h"
#include "sa_rl/envs/mujoco_env.h"

namespace sa_rl::algorithms {
namespace {

std::string error_of(const std::string& yaml) {
  return test::input_error_of(
      [&] { PpoConfig::from_config(ConfigNode::from_string(yaml, "ppo.yaml")); });
}

TEST(PpoConfig, ReadsOverridesAndRejectsBadKeys) {
  const PpoConfig c = PpoConfig::from_config(ConfigNode::from_string(
      "policy_lr: 4.0e-4\nhidden: [32, 16]\nactivation: relu\nanneal_lr: false\n", "ppo.yaml"));
  EXPECT_FLOAT_EQ(c.policy_lr, 4e-4);
  EXPECT_EQ(c.hidden, (std::vector<int>{32, 16}));
  EXPECT_EQ(c.activation, nn::Activation::kRelu);
  EXPECT_FALSE(c.anneal_lr);
  EXPECT_EQ(c.epochs, 10);  // default kept
  EXPECT_NE(error_of("polcy_lr: 1e-3\n")
                .find("ppo.yaml: polcy_lr: unknown key (allowed: steps_per_iteration, epochs"),
            std::string::npos);
  EXPECT_EQ(error_of("gamma: 1.5\n"),
            "ppo.yaml: gamma: expected a number in [0.000000, 1.000000], got \"1.5\"");
  EXPECT_EQ(error_of("epochs: 0\n"),
            "ppo.yaml: epochs: expected an integer in [1, 10000], got \"0\"");
  // Sizes are capped before anything is allocated.
  EXPECT_EQ(error_of("hidden: [64, 1000000000]\n"),
            "ppo.yaml: hidden[1]: expected an integer in [1, 16384], got \"1000000000\"");
  EXPECT_NE(
      error_of("activation: sigmoid\n").find("ppo.yaml: activation: unknown activation 'sigmoid'"),
      std::string::npos);
  EXPECT_NE(
      error_of("steps_per_iteration: 16\nminibatches: 32\n").find("minibatches: expected at most"),
      std::string::npos);
}

// A one-step problem with a known answer: the reward is -(a - 2)^2 whatever the state, so the
// policy mean must move to 2.
TEST(Ppo, MovesTheMeanToTheBestAction) {
  PpoConfig c;
  c.steps_per_iteration = 512;
  c.minibatches = 8;
  c.epochs = 5;
  c.policy_lr = 3e-3;
  c.anneal_lr = false;
  c.hidden = {16};
  PpoLearner learner(1, 1, c, 1);
  Rng rng(2);
  const nn::Matrix obs = nn::Matrix::Zero(512, 1);
  for (int it = 0; it < 150; ++it) {
    PpoBatch b;
    b.observations = obs;
    b.actions = learner.policy().sample(obs, rng, &b.log_probs);
    b.values = nn::Matrix::Zero(512, 1);
    b.advantages = -(b.actions.array() - 2.0f).square();
    b.returns = b.advantages;
    learner.update(b, 0.0);
  }
  EXPECT_NEAR(learner.policy().mean.predict(nn::Matrix::Zero(1, 1))(0, 0), 2.0, 0.2);
  EXPECT_LT(learner.policy().log_std[0], 0.0);  // and it became more certain
}

struct TrainResult {
  std::vector<double> mean_returns;
  std::vector<float> policy_params;
  double kl_certificate = 0;  // IBP KL bound on the last iteration's states
  double last_regularizer = 0;
};

TrainResult train_pendulum(uint64_t seed, int iterations, PpoConfig c = {},
                           double certificate_eps = 0.1) {
  c.steps_per_iteration = 1024;
  c.minibatches = 16;
  envs::VectorEnv env("InvertedPendulum-v2", 4, seed, 1);
  nn::ObservationFilter filter(env.observation_size(), c.observation_clip);
  RolloutCollector collector(env, filter, c.reward_clip);
  PpoLearner learner(env.observation_size(), env.action_size(), c, seed);
  Rng rng(seed + 1);
  TrainResult r;
  for (int it = 0; it < iterations; ++it) {
    std::vector<envs::FinishedEpisode> done;
    const PpoBatch b =
        collector.collect(learner.policy(), learner.value_function(),
                          c.steps_per_iteration / env.size(), c.gamma, c.gae_lambda, rng, &done);
    double total = 0;
    for (const auto& e : done) total += e.episode_return;
    r.mean_returns.push_back(done.empty() ? c.steps_per_iteration / env.size()
                                          : total / done.size());
    const PpoStats st = learner.update(b, it / static_cast<double>(iterations), 1.0 / iterations);
    r.last_regularizer = st.regularizer;
    if (it + 1 == iterations) {
      const bounds::InputBox<float> box = bounds::linf_box<float>(
          b.observations, static_cast<float>(certificate_eps), std::make_pair(-10.0f, 10.0f));
      nn::Tape<float> t(false);
      const bounds::OutputBounds<float> bb =
          bounds::compute_bounds(t, learner.policy().mean, box, bounds::Method::kIbp);
      nn::Matrix ls(1, 1);
      ls(0, 0) = learner.policy().log_std[0];
      r.kl_certificate =
          bounds::gaussian_kl_upper_bound(
              bb, t.constant(learner.policy().mean.predict(b.observations)), t.constant(ls))
              .value()
              .mean();
    }
  }
  r.policy_params = learner.policy().mean.parameters();
  return r;
}

TEST(Ppo, LearnsInvertedPendulum) {
  const TrainResult r = train_pendulum(7, 25);
  const double first = r.mean_returns.front();
  const double last = *std::max_element(r.mean_returns.end() - 3, r.mean_returns.end());
  EXPECT_LT(first, 30.0);  // random policies drop the pole within a few dozen steps
  EXPECT_GT(last, 10 * first) << "returns did not improve: first " << first << ", last " << last;
  EXPECT_GT(last, 150.0);
}

TEST(Ppo, SameSeedSameRun) {
  const TrainResult a = train_pendulum(3, 2), b = train_pendulum(3, 2);
  EXPECT_EQ(a.mean_returns, b.mean_returns);
  EXPECT_EQ(a.policy_params, b.policy_params);
}

}  // namespace
}  // namespace sa_rl::algorithms

namespace sa_rl::algorithms {
namespace {

TEST(Ppo, ChunkedCollectionGivesTheSameBatch) {
  PpoConfig c;
  auto run = [&](std::vector<int> chunk_steps) {
    envs::VectorEnv env("Hopper-v3", 3, 11, 1);
    nn::ObservationFilter filter(env.observation_size(), 10.0);
    RolloutCollector collector(env, filter, c.reward_clip);
    PpoLearner learner(env.observation_size(), env.action_size(), c, 5);
    Rng rng(6);
    std::vector<StepChunk> chunks;
    for (int steps : chunk_steps)
      chunks.push_back(
          collector.collect_steps(learner.policy(), learner.value_function(), steps, rng));
    std::vector<const StepChunk*> pointers;
    for (const StepChunk& ch : chunks) pointers.push_back(&ch);
    return make_ppo_batch(pointers, c.gamma, c.gae_lambda, c.reward_clip);
  };
  const PpoBatch whole = run({40}), pieces = run({16, 8, 16});
  EXPECT_EQ(whole.observations, pieces.observations);
  EXPECT_EQ(whole.actions, pieces.actions);
  EXPECT_EQ(whole.advantages, pieces.advantages);  // GAE runs across the chunk boundaries
  EXPECT_EQ(whole.returns, pieces.returns);
  const PpoBatch both = concatenate({whole, pieces});
  EXPECT_EQ(both.observations.rows(), 2 * whole.observations.rows());
  EXPECT_EQ(nn::Matrix(both.returns.bottomRows(whole.returns.rows())), pieces.returns);
}

// The adversarial-training baselines attack a fraction of the steps: those and only those are
// flagged perturbed, the fraction is near the ratio, and the schedule has a stream of its own
// (with a perturbation that changes nothing, the actions equal an unattacked run's).
TEST(Ppo, AttackRatioPerturbsThatFractionOfTheStepsAndFlagsThem) {
  PpoConfig c;
  auto run = [&](const Perturbation* perturb, double ratio, int* perturbed_steps) {
    envs::VectorEnv env("Hopper-v3", 2, 11, 1);
    nn::ObservationFilter filter(env.observation_size(), 10.0);
    filter.set_frozen(true);  // so that the clean observations can be recomputed afterwards
    RolloutCollector collector(env, filter, c.reward_clip);
    collector.set_perturb_ratio(ratio, 99);
    PpoLearner learner(env.observation_size(), env.action_size(), c, 5);
    Rng rng(6);
    const StepChunk chunk =
        collector.collect_steps(learner.policy(), learner.value_function(), 400, rng, perturb);
    int flagged = 0;
    const nn::Matrix clean = filter.normalize(chunk.raw_observations);
    for (int t = 0; t < chunk.steps; ++t) {
      const bool p0 = chunk.perturbed[static_cast<size_t>(2 * t)] != 0;
      EXPECT_EQ(p0, chunk.perturbed[static_cast<size_t>(2 * t + 1)] != 0) << "a step is one unit";
      flagged += p0 ? 1 : 0;
      if (perturb != nullptr && !p0) {
        EXPECT_LT((chunk.observations.middleRows(2 * t, 2) - clean.middleRows(2 * t, 2))
                      .cwiseAbs()
                      .maxCoeff(),
                  1e-4f)
            << "step " << t << " is flagged clean but was perturbed";
      }
    }
    if (perturbed_steps != nullptr) *perturbed_steps = flagged;
    return chunk.actions;
  };
  const Perturbation shift = [](const nn::Matrix& o) {
    return nn::Matrix((o.array() + 0.05f).matrix());
  };
  int flagged = 0;
  run(&shift, 0.5, &flagged);
  EXPECT_GT(flagged, 160);
  EXPECT_LT(flagged, 240);
  run(&shift, 1.0, &flagged);
  EXPECT_EQ(flagged, 400);
  const Perturbation identity = [](const nn::Matrix& o) { return o; };
  EXPECT_EQ(run(&identity, 0.3, &flagged), run(nullptr, 1.0, nullptr));
  EXPECT_GT(flagged, 80);
  EXPECT_LT(flagged, 160);
  envs::VectorEnv env("Hopper-v3", 1, 1, 1);
  nn::ObservationFilter filter(env.observation_size(), 10.0);
  RolloutCollector collector(env, filter, c.reward_clip);
  EXPECT_THROW(collector.set_perturb_ratio(0.0, 1), std::invalid_argument);
  EXPECT_THROW(collector.set_perturb_ratio(1.5, 1), std::invalid_argument);
}

TEST(Ppo, RecordedSimulatorStatesGiveEachRowsObservationExactlyAndChangeNothing) {
  PpoConfig c;
  auto collect = [&](bool record) {
    envs::VectorEnv env("Hopper-v3", 3, 4, 1);
    nn::ObservationFilter filter(env.observation_size(), 10.0);
    RolloutCollector collector(env, filter, c.reward_clip);
    collector.set_record_simulator_states(record);
    PpoLearner learner(env.observation_size(), env.action_size(), c, 2);
    Rng rng(8);
    return collector.collect_steps(learner.policy(), learner.value_function(), 300, rng);
  };
  const StepChunk plain = collect(false), recorded = collect(true);
  EXPECT_EQ(plain.simulator_states.size(), 0);
  EXPECT_EQ(recorded.actions, plain.actions) << "recording changes nothing of the run";
  ASSERT_EQ(recorded.simulator_states.rows(), recorded.raw_observations.rows());
  ASSERT_EQ(recorded.simulator_states.cols(), 12);  // Hopper: nq 6 + nv 6
  // Setting a row's state reproduces the observation the policy was given in it, episode starts
  // after an auto-reset included (300 steps of a random Hopper span several episodes).
  const std::unique_ptr<envs::Env> env = envs::make_env("Hopper-v3");
  auto& probe = dynamic_cast<envs::MujocoEnv&>(*env);
  int episode_starts = 0;
  for (Eigen::Index r = 0; r < recorded.simulator_states.rows(); ++r) {
    const Eigen::VectorXd state = recorded.simulator_states.row(r).transpose();
    probe.set_state(state.head(6), state.tail(6));
    const Eigen::VectorXf seen = probe.observation().cast<float>();
    EXPECT_LT((seen - recorded.raw_observations.row(r).transpose()).cwiseAbs().maxCoeff(), 1e-5f)
        << "row " << r;
    if (r >= 3 && recorded.terminated[static_cast<size_t>(r - 3)]) ++episode_starts;
  }
  EXPECT_GT(episode_starts, 0);
}

nn::Matrix standard_normal(Eigen::Index rows, Eigen::Index cols, Rng& rng) {
  nn::Matrix m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(rng.normal());
  return m;
}

const char* solver_name(Regularizer which) {
  return which == Regularizer::kSgld ? "sgld" : "convex";
}

// The small policies of the regularizer-gradient tests: PPO's defaults with one hidden layer.
PpoConfig small_config() {
  PpoConfig c;
  c.hidden = {16};
  return c;
}

TEST(SaPpo, SgldRegularizerIsBelowTheConvexUpperBound) {
  PpoConfig c;
  PpoLearner learner(11, 3, c, 4);
  Rng rng(5);
  const nn::Matrix states = standard_normal(64, 11, rng);
  for (double eps : {0.01, 0.075, 0.3}) {
    const double sgld = learner.regularizer_value(states, eps, Regularizer::kSgld);
    const double crown_ibp = learner.regularizer_value(states, eps, Regularizer::kConvex, 0.0);
    const double ibp = learner.regularizer_value(states, eps, Regularizer::kConvex, 1.0);
    EXPECT_GT(sgld, 0) << eps;
    EXPECT_LE(sgld, crown_ibp * (1 + 1e-5)) << eps;  // a value found in the ball <= a bound
    EXPECT_LE(crown_ibp, ibp * (1 + 1e-5)) << eps;   // CROWN-IBP is tighter than IBP here
  }
  EXPECT_EQ(learner.regularizer_value(states, 0.0, Regularizer::kSgld), 0.0);
}

// Where the regularizer's gradient goes: SGLD (as the reference) holds the clean mean constant,
// so nothing reaches the parameters through mu(s); the convex bound's gradient flows through both.
TEST(SaPpo, SgldRegularizerHoldsTheCleanMeanConstant) {
  const PpoConfig c = small_config();
  PpoLearner learner(5, 2, c, 3);
  const GaussianPolicy& policy = learner.policy();
  Rng rng(8);
  const nn::Matrix obs = standard_normal(32, 5, rng);
  const size_t n = policy.mean.layout().total;
  auto norm = [](const std::vector<float>& g) {
    double s = 0;
    for (float v : g) s += static_cast<double>(v) * v;
    return std::sqrt(s);
  };
  for (Regularizer which : {Regularizer::kSgld, Regularizer::kConvex}) {
    std::vector<float> through_clean(n, 0.0f), through_perturbed(n, 0.0f);
    nn::Tape<float> t;
    nn::Var<float> mu = policy.mean.forward(t, t.constant(obs), &through_clean);
    nn::Var<float> ls = t.constant(nn::Matrix::Constant(1, 2, -0.5f));
    nn::Var<float> r =
        sa_regularizer(t, policy, obs, mu, ls, 0.2, which, 0.5, c, rng, &through_perturbed);
    t.backward(r);
    const char* name = solver_name(which);
    EXPECT_GT(r.value()(0, 0), 0) << name;
    EXPECT_GT(norm(through_perturbed), 0) << name;
    if (which == Regularizer::kSgld)
      EXPECT_EQ(norm(through_clean), 0) << name;
    else
      EXPECT_GT(norm(through_clean), 1e-3 * norm(through_perturbed)) << name;
  }
}

// The gradient into log_std (the reference's default, robust_detach_log_std false) against
// central differences, with the same search (same rng state) at every evaluation.
TEST(SaPpo, RegularizerGradientIntoLogStdMatchesFiniteDifferences) {
  const PpoConfig c = small_config();
  PpoLearner learner(5, 3, c, 6);
  const GaussianPolicy& policy = learner.policy();
  Rng data(9);
  const nn::Matrix obs = standard_normal(16, 5, data);
  const nn::Matrix mu = policy.mean.predict(obs);
  for (Regularizer which : {Regularizer::kSgld, Regularizer::kConvex}) {
    const char* name = solver_name(which);
    auto value_and_grad = [&](std::vector<float> ls, std::vector<float>* g) {
      Rng rng(21);
      nn::Tape<float> t;
      std::vector<float> g_ls(ls.size(), 0.0f);
      nn::Var<float> r = sa_regularizer(
          t, policy, obs, t.constant(mu),
          t.parameter(ls.data(), 1, static_cast<Eigen::Index>(ls.size()), g_ls.data()), 0.2, which,
          0.5, c, rng, nullptr);
      t.backward(r);
      if (g != nullptr) *g = g_ls;
      return static_cast<double>(r.value()(0, 0));
    };
    const std::vector<float> ls = {-0.3f, 0.1f, -0.7f};
    std::vector<float> g;
    const double r0 = value_and_grad(ls, &g);
    EXPECT_GT(r0, 0) << name;
    for (size_t j = 0; j < ls.size(); ++j) {
      const float h = 1e-2f;
      std::vector<float> up = ls, down = ls;
      up[j] += h;
      down[j] -= h;
      const double fd = (value_and_grad(up, nullptr) - value_and_grad(down, nullptr)) / (2 * h);
      EXPECT_LT(g[j], 0) << name << " dim " << j;  // a wider sigma lowers the KL
      EXPECT_NEAR(g[j], fd, 2e-2 * std::abs(fd) + 1e-6) << name << " dim " << j;
    }
  }
}

// With the gradient into log_std the regularizer widens sigma; detached, it cannot.
TEST(SaPpo, RegularizerWidensSigmaUnlessDetached) {
  auto log_std_after = [](bool detach) {
    PpoConfig c = small_config();
    c.steps_per_iteration = 256;
    c.minibatches = 4;
    c.epochs = 2;
    c.regularizer = Regularizer::kSgld;
    c.kappa = 100.0;
    c.robust_eps = 0.5;
    c.robust_eps_ramp = 0;
    c.robust_detach_log_std = detach;
    PpoLearner learner(4, 2, c, 12);
    // Full-size outputs: the shipped 0.01-gain last layer starts with a regularizer near 0.
    GaussianPolicy sharp = learner.policy();
    Rng init(14);
    sharp.mean.initialize_orthogonal(init, std::sqrt(2.0), 1.0);
    learner.restore(sharp, learner.value_function());
    Rng rng(13);
    PpoBatch b;
    b.observations = standard_normal(256, 4, rng);
    b.actions = learner.policy().sample(b.observations, rng, &b.log_probs);
    b.values = nn::Matrix::Zero(256, 1);
    b.advantages = standard_normal(256, 1, rng);
    b.returns = b.advantages;
    learner.update(b, 0.0);
    return learner.policy().log_std;
  };
  const std::vector<float> attached = log_std_after(false), detached = log_std_after(true);
  for (size_t j = 0; j < attached.size(); ++j) {
    EXPECT_GT(attached[j], detached[j] + 1e-3f) << "dim " << j;
    EXPECT_GT(attached[j], 0.0f) << "dim " << j;  // from the initial log_std 0
  }
}

TEST(SaPpo, ConfigReadsTheRegularizerKeys) {
  const PpoConfig c = PpoConfig::from_config(ConfigNode::from_string(
      "regularizer: convex\nkappa: 0.03\nrobust_eps: 0.05\nsgld_steps: 5\nconvex_inner: crown\n"
      "robust_detach_log_std: true\n",
      "sa.yaml"));
  EXPECT_TRUE(c.robust_detach_log_std);
  EXPECT_FALSE(PpoConfig().robust_detach_log_std);  // the reference's default
  EXPECT_EQ(c.regularizer, Regularizer::kConvex);
  EXPECT_DOUBLE_EQ(c.kappa, 0.03);
  EXPECT_DOUBLE_EQ(c.robust_eps, 0.05);
  EXPECT_EQ(c.sgld_steps, 5);
  EXPECT_NE(error_of("regularizer: pgd\n").find("expected none, sgld or convex"),
            std::string::npos);
  EXPECT_NE(error_of("convex_inner: ibp\n").find("expected crown-ibp or crown"), std::string::npos);
  EXPECT_NE(error_of("kappa: -1\n").find("kappa"), std::string::npos);
}

TEST(SaPpo, EveryShippedConfigLoads) {
  int files = 0;
  for (const char* dir : {"ppo", "sa_ppo_sgld", "sa_ppo_convex"}) {
    for (const auto& entry :
         std::filesystem::directory_iterator(std::string(SA_RL_SOURCE_DIR) + "/config/" + dir)) {
      const PpoConfig c = PpoConfig::from_config(ConfigNode::load_file(entry.path().string()));
      EXPECT_EQ(c.regularizer == Regularizer::kNone, std::string(dir) == "ppo") << entry.path();
      ++files;
    }
  }
  EXPECT_GE(files, 10);
}

// The paper's claim at small scale: the same seeded run with the SA regularizer ends with a
// tighter KL certificate than without it.
TEST(SaPpo, RegularizedRunHasALowerKlCertificateThanPpo) {
  PpoConfig plain;
  const TrainResult ppo = train_pendulum(11, 20, plain, 0.1);
  for (Regularizer which : {Regularizer::kSgld, Regularizer::kConvex}) {
    PpoConfig sa;
    sa.regularizer = which;
    sa.kappa = 1.0;
    sa.robust_eps = 0.1;
    const TrainResult r = train_pendulum(11, 20, sa, 0.1);
    EXPECT_GT(r.last_regularizer, 0);
    EXPECT_LT(r.kl_certificate, 0.8 * ppo.kl_certificate)
        << solver_name(which) << ": " << r.kl_certificate << " vs PPO " << ppo.kl_certificate;
    std::printf("%s: KL certificate %.4f, PPO %.4f\n", solver_name(which), r.kl_certificate,
                ppo.kl_certificate);
  }
}

TEST(RewardScaler, DividesByTheRunningStdOfTheDiscountedReturn) {
  // Two copies, three steps; copy 0's episode ends after step 1 (its return restarts).
  StepChunk c;
  c.steps = 3;
  c.envs = 2;
  c.rewards.resize(6, 1);
  c.rewards << 1, 2, 3, 4, 5, 6;  // row t * 2 + i
  c.terminated = {0, 0, 1, 0, 0, 0};
  c.truncated = {0, 0, 0, 0, 0, 0};
  const double gamma = 0.5;
  RewardScaler scaler(gamma);
  StepChunk scaled = c;
  scaler.apply(7, scaled);
  // By hand: the returns pushed, in row order, and the sample std after each push.
  const std::vector<double> g = {1, 2, 0.5 * 1 + 3, 0.5 * 2 + 4, 5, 0.5 * 5 + 6};
  std::vector<double> pushed;
  for (int r = 0; r < 6; ++r) {
    pushed.push_back(g[static_cast<size_t>(r)]);
    double mean = 0;
    for (double x : pushed) mean += x / static_cast<double>(pushed.size());
    double var = mean * mean;  // one sample: the reference's convention
    if (pushed.size() > 1) {
      var = 0;
      for (double x : pushed)
        var += (x - mean) * (x - mean) / static_cast<double>(pushed.size() - 1);
    }
    EXPECT_NEAR(scaled.rewards(r, 0), c.rewards(r, 0) / (std::sqrt(var) + 1e-8), 1e-5) << r;
  }
  // The state round-trips: a restored scaler continues exactly like the original.
  RewardScaler restored(gamma);
  restored.restore(scaler.state());
  StepChunk a = c, b = c;
  scaler.apply(7, a);
  restored.apply(7, b);
  for (int r = 0; r < 6; ++r) EXPECT_FLOAT_EQ(a.rewards(r, 0), b.rewards(r, 0));
  EXPECT_GT(scaler.std(), 0);
}

}  // namespace
}  // namespace sa_rl::algorithms
