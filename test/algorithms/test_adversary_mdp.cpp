#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "sa_rl/algorithms/collectors.h"
#include "sa_rl/algorithms/adversary_mdp.h"
#include "sa_rl/attacks/attack.h"
#include "sa_rl/attacks/paad.h"
#include "sa_rl/common/error.h"
#include "sa_rl/envs/vector_env.h"
#include "sa_rl/samdp/samdp.h"
#include "sa_rl/samdp/solver.h"
#include "samdp/random_samdp.h"

namespace sa_rl::algorithms {
namespace {

const std::string kVictim = std::string(SA_RL_SOURCE_DIR) + "/test/fixtures/ppo_pendulum";
const std::string kTask = "InvertedPendulum-v2";

Eigen::VectorXd normalized(const PolicySnapshot& v, const Eigen::VectorXd& raw) {
  const nn::Matrix row = raw.transpose().cast<float>();
  return v.policy.observation_filter->normalize(row).row(0).transpose().cast<double>();
}

// Step for step against the task stepped by hand with the victim's mean action on s + eps *
// hardtanh(a): the adversary's observation is the victim-normalized state, its reward the task's
// reward negated, the episode ends with the task's; the victim's view stays in the ball.
TEST(AdversaryMdp, IsTheTaskSeenThroughThePerturbationWithTheRewardNegated) {
  const AdversaryTask task{kVictim, 0.3, true};
  const auto victim = load_victim(kTask, task);
  AdversaryMdp adversary(envs::make_env(kTask), victim, task.eps, true);
  auto reference = envs::make_env(kTask);
  const GaussianPolicy policy{victim->policy.network, victim->policy.log_std};
  ASSERT_EQ(adversary.observation_size(), reference->observation_size());
  ASSERT_EQ(adversary.action_size(), reference->observation_size());
  EXPECT_EQ(adversary.action_low(), Eigen::VectorXd::Constant(4, -1.0));
  EXPECT_EQ(adversary.action_high(), Eigen::VectorXd::Constant(4, 1.0));
  Rng rng(3);
  int steps = 0, episodes = 0;
  double adversary_return = 0, task_return = 0;
  for (uint64_t seed = 1; episodes < 3; ++seed, ++episodes) {
    Eigen::VectorXd s = adversary.reset(seed);
    Eigen::VectorXd raw = reference->reset(seed);
    ASSERT_EQ(s, normalized(*victim, raw));
    for (;;) {
      Eigen::VectorXd a(4);
      for (int j = 0; j < 4; ++j) a(j) = rng.normal() * 2;  // often past the clipping
      const envs::StepResult r = adversary.step(a);
      const nn::Matrix seen = attacks::squashed_perturbation(
          s.transpose().cast<float>(), a.transpose().cast<float>(), task.eps, {});
      ASSERT_EQ(adversary.last_victim_observation(), seen.row(0).transpose().cast<double>());
      ASSERT_LE((adversary.last_victim_observation() - s).cwiseAbs().maxCoeff(), task.eps + 1e-6);
      const envs::StepResult t =
          reference->step(policy.mode(seen, nullptr).row(0).transpose().cast<double>());
      ASSERT_EQ(r.reward, -t.reward);
      ASSERT_EQ(r.terms[0], r.reward);
      ASSERT_EQ(r.terminated, t.terminated);
      ASSERT_EQ(r.truncated, t.truncated);
      ASSERT_EQ(r.observation, normalized(*victim, t.observation));
      adversary_return += r.reward;
      task_return += t.reward;
      s = r.observation;
      ++steps;
      if (r.terminated || r.truncated) break;
    }
  }
  EXPECT_GT(steps, 3);
  EXPECT_EQ(adversary_return, -task_return);
}

// PA-AD's director MDP: its action is a direction over the victim's actions; the victim sees
// PA-AD's actor's perturbation (each entry +-eps or 0), acts with its mean there, and the
// director's reward is the task's negated.
TEST(AdversaryMdp, PaadsDirectorStepsTheTaskThroughTheActorsPerturbation) {
  const AdversaryTask task{kVictim, 0.3, true, AdversaryKind::kPolicy};
  const auto victim = load_victim(kTask, task);
  const std::unique_ptr<envs::Env> made = task_factory(kTask, task)(envs::EnvOptions{});
  EXPECT_EQ(made->action_size(), 1) << "the pendulum victim's one action";
  AdversaryMdp director(envs::make_env(kTask), victim, task.eps, true, AdversaryKind::kPolicy);
  auto reference = envs::make_env(kTask);
  const GaussianPolicy policy{victim->policy.network, victim->policy.log_std};
  ASSERT_EQ(director.action_size(), 1);
  Eigen::VectorXd s = director.reset(5);
  reference->reset(5);
  Rng rng(6);
  int faces = 0;
  for (int t = 0; t < 40; ++t) {
    Eigen::VectorXd d(1);
    d(0) = rng.normal();
    const envs::StepResult r = director.step(d);
    for (int j = 0; j < 4; ++j) {
      const double moved = std::abs(director.last_victim_observation()(j) - s(j));
      ASSERT_TRUE(std::abs(moved - task.eps) < 1e-5 || moved < 1e-6) << moved;
      faces += std::abs(moved - task.eps) < 1e-5;
    }
    const nn::Matrix seen = director.last_victim_observation().transpose().cast<float>();
    const envs::StepResult ref =
        reference->step(policy.mode(seen, nullptr).row(0).transpose().cast<double>());
    ASSERT_EQ(r.reward, -ref.reward);
    ASSERT_EQ(r.terminated, ref.terminated);
    s = r.observation;
    if (r.terminated || r.truncated) break;
  }
  EXPECT_GT(faces, 0);
  EXPECT_THROW(director.step(Eigen::VectorXd::Zero(4)), std::invalid_argument);
}

// A recurrent victim (ppo_lstm): it acts with its mean from the LSTM state it carries through
// the episode, advanced by what it saw and zeroed at reset; as PA-AD's director's victim its
// step at that state is what PA-AD's actor differentiates. Checked step for step against the
// task stepped by hand.
TEST(AdversaryMdp, ARecurrentVictimCarriesItsStateThroughTheEpisode) {
  const auto ppo = load_victim(kTask, AdversaryTask{kVictim, 0.3, true});
  auto victim = std::make_shared<PolicySnapshot>();
  victim->algorithm = "ppo_lstm";
  victim->kind = PolicyKind::kRecurrentGaussian;
  Rng init(8);
  victim->policy.recurrent = nn::RecurrentNetwork(4, 8, 6, 1);
  victim->policy.recurrent->initialize_reference(init, 1.0, 1.0);
  victim->policy.log_std = {-0.5f};
  victim->policy.observation_filter = ppo->policy.observation_filter;
  for (const AdversaryKind kind : {AdversaryKind::kState, AdversaryKind::kPolicy}) {
    SCOPED_TRACE(adversary_kind_name(kind));
    AdversaryMdp adversary(envs::make_env(kTask), victim, 0.3, true, kind);
    auto reference = envs::make_env(kTask);
    const RecurrentGaussianPolicy policy{*victim->policy.recurrent, victim->policy.log_std};
    Rng rng(9), unused(10);
    for (uint64_t seed = 1; seed <= 2; ++seed) {
      Eigen::VectorXd s = adversary.reset(seed);
      reference->reset(seed);
      nn::LstmState<float> state = nn::LstmState<float>::zeros(1, 6);
      for (int t = 0; t < 30; ++t) {
        Eigen::VectorXd a(adversary.action_size());
        for (Eigen::Index j = 0; j < a.size(); ++j) a(j) = rng.normal();
        const envs::StepResult r = adversary.step(a);
        const nn::Matrix seen = adversary.last_victim_observation().transpose().cast<float>();
        ASSERT_LE((adversary.last_victim_observation() - s).cwiseAbs().maxCoeff(), 0.3 + 1e-6);
        const nn::Matrix action = policy.act(seen, state, true, unused);
        const envs::StepResult ref = reference->step(action.row(0).transpose().cast<double>());
        ASSERT_EQ(r.reward, -ref.reward) << "step " << t;
        s = r.observation;
        if (r.terminated || r.truncated) break;
      }
    }
  }
  // Without a log std it is not a Gaussian victim of the task.
  auto headless = std::make_shared<PolicySnapshot>(*victim);
  headless->policy.log_std.clear();
  EXPECT_THROW(AdversaryMdp(envs::make_env(kTask), headless, 0.3, true), InputError);
}

// A DQN victim (PA-AD's Atari director, and SA-RL's adversary): the director's action has one
// entry fewer than the victim's actions; the victim sees the Atari actor's perturbation clipped
// to the cells' [0, 1], acts greedily there, and the director's reward is the task's negated.
TEST(AdversaryMdp, ADqnVictimActsGreedilyOnTheDirectorsPerturbation) {
  const std::string dqn = std::string(SA_RL_SOURCE_DIR) + "/test/fixtures/dqn_breakout_checkpoint";
  const std::string game = "MinAtar/Breakout-v1";
  for (const AdversaryKind kind : {AdversaryKind::kPolicy, AdversaryKind::kState}) {
    const AdversaryTask task{dqn, 0.2, true, kind};
    const auto victim = load_victim(game, task);
    const std::unique_ptr<envs::Env> director = task_factory(game, task)(envs::EnvOptions{});
    auto reference = envs::make_env(game);
    ASSERT_EQ(reference->num_actions(), 3);
    ASSERT_EQ(director->action_size(), kind == AdversaryKind::kPolicy ? 2 : 400);
    EXPECT_EQ(director->num_actions(), 0) << "the director's own actions are continuous";
    auto& mdp = dynamic_cast<AdversaryMdp&>(*director);
    Eigen::VectorXd s = director->reset(11);
    ASSERT_EQ(s, reference->reset(11));
    Rng rng(12);
    int moved = 0, steps = 0;
    for (; steps < 200; ++steps) {
      Eigen::VectorXd a(director->action_size());
      for (Eigen::Index j = 0; j < a.size(); ++j) a(j) = rng.normal();
      const envs::StepResult r = director->step(a);
      const Eigen::VectorXd& seen = mdp.last_victim_observation();
      ASSERT_LE((seen - s).cwiseAbs().maxCoeff(), task.eps + 1e-6);
      ASSERT_GE(seen.minCoeff(), 0.0);
      ASSERT_LE(seen.maxCoeff(), 1.0);
      if (kind == AdversaryKind::kPolicy) {
        const nn::Matrix expected = attacks::paad_q_perturb(
            victim->policy.network, s.transpose().cast<float>(), a.transpose().cast<float>(),
            task.eps, {}, std::make_pair(0.0f, 1.0f));
        ASSERT_EQ(seen, expected.row(0).transpose().cast<double>());
      }
      moved += (seen - s).cwiseAbs().maxCoeff() > 0;
      Eigen::Index greedy = 0;
      victim->policy.network.predict(seen.transpose().cast<float>()).row(0).maxCoeff(&greedy);
      const envs::StepResult t =
          reference->step(Eigen::VectorXd::Constant(1, static_cast<double>(greedy)));
      ASSERT_EQ(r.reward, -t.reward);
      ASSERT_EQ(r.observation, t.observation);
      ASSERT_EQ(r.terminated, t.terminated);
      s = r.observation;
      if (r.terminated || r.truncated) break;
    }
    EXPECT_GT(moved, steps / 2) << adversary_kind_name(kind);
  }
}

// A DDPG victim: raw observations, the ball scaled per dimension by its eps_scale (the state
// std), the actor's action clipped to the task's box.
TEST(AdversaryMdp, ADeterministicVictimSeesTheScaledBall) {
  const std::string ddpg =
      std::string(SA_RL_SOURCE_DIR) + "/test/fixtures/ddpg_pendulum_checkpoint";
  auto victim = std::make_shared<PolicySnapshot>(*load_victim(kTask, {ddpg, 0.3, true}));
  victim->policy.eps_scale = {0.05f, 0.1f, 0.4f, 0.7f};
  AdversaryMdp adversary(envs::make_env(kTask), victim, 0.3, true);
  auto reference = envs::make_env(kTask);
  Eigen::VectorXd s = adversary.reset(4);
  ASSERT_EQ(s, reference->reset(4).cast<float>().cast<double>());
  Rng rng(8);
  for (int t = 0; t < 50; ++t) {
    Eigen::VectorXd a(4);
    for (int j = 0; j < 4; ++j) a(j) = rng.normal() * 2;
    const envs::StepResult r = adversary.step(a);
    for (int j = 0; j < 4; ++j) {
      const double moved = adversary.last_victim_observation()(j) - s(j);
      const double radius = 0.3 * victim->policy.eps_scale[static_cast<size_t>(j)];
      ASSERT_LE(std::abs(moved), radius * (1 + 1e-5));
      if (std::abs(a(j)) >= 1) {
        ASSERT_NEAR(std::abs(moved), radius, 1e-5);
      }
    }
    const nn::Matrix seen = adversary.last_victim_observation().transpose().cast<float>();
    Eigen::VectorXd action = victim->policy.network.predict(seen).row(0).transpose().cast<double>();
    action = action.cwiseMax(reference->action_low()).cwiseMin(reference->action_high());
    const envs::StepResult ref = reference->step(action);
    ASSERT_EQ(r.reward, -ref.reward);
    ASSERT_EQ(r.observation, ref.observation.cast<float>().cast<double>());
    s = r.observation;
    if (r.terminated || r.truncated) break;
  }
}

TEST(AdversaryMdp, RefusesWhatIsNotAVictimOfTheTask) {
  auto message = [](const std::string& env, const AdversaryTask& task) {
    try {
      task_factory(env, task);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message("Hopper-v3", {kVictim, 0.1, true}).find("InvertedPendulum-v2"),
            std::string::npos);
  EXPECT_NE(message(kTask, {kVictim, 0.0, true}).find("eps"), std::string::npos);
  EXPECT_NE(message(kTask, {kVictim, -1.0, true}).find("eps"), std::string::npos);
  // A Q network is a victim of its discrete task only; a Gaussian policy is not one of a discrete
  // task.
  const std::string dqn = std::string(SA_RL_SOURCE_DIR) + "/test/fixtures/dqn_breakout_checkpoint";
  EXPECT_EQ(message("MinAtar/Breakout-v1", {dqn, 0.1, true, AdversaryKind::kPolicy}), "accepted");
  EXPECT_NE(message("MinAtar/Freeway-v1", {dqn, 0.1, true}).find("Breakout"), std::string::npos);
  EXPECT_NE(message(kTask, {dqn, 0.1, true}).find("Breakout"), std::string::npos);
  {
    const PolicySnapshot gaussian = *load_victim(kTask, {kVictim, 0.1, true});
    try {
      check_victim(*envs::make_env("MinAtar/Breakout-v1"), gaussian);
      ADD_FAILURE() << "a Gaussian policy accepted as a victim of a discrete task";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("expected a Q network (DQN)"), std::string::npos)
          << e.what();
    }
  }
  EXPECT_NE(message(kTask, {"/nonexistent", 0.1, true}).find("/nonexistent"), std::string::npos);
  // Without a victim the factory makes the task itself.
  EXPECT_EQ(task_factory(kTask, {})(envs::EnvOptions{})->action_size(), 1);
  // A stochastic victim is seeded by the episode: the same seed, the same episode.
  AdversaryMdp a(envs::make_env(kTask), load_victim(kTask, {kVictim, 0.3, false}), 0.3, false);
  AdversaryMdp b(envs::make_env(kTask), load_victim(kTask, {kVictim, 0.3, false}), 0.3, false);
  a.reset(7);
  b.reset(7);
  for (int t = 0; t < 20; ++t) {
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(4);
    const envs::StepResult ra = a.step(zero), rb = b.step(zero);
    ASSERT_EQ(ra.observation, rb.observation);
    if (ra.terminated || ra.truncated) break;
  }
  EXPECT_THROW(a.step(Eigen::VectorXd::Zero(3)), std::invalid_argument);
  EXPECT_THROW(a.step(Eigen::VectorXd::Constant(4, std::nan(""))), std::invalid_argument);
}

// Lemma 1 checked exactly: PPO (the graph's core code, on the one-hot adversary MDP) learns an
// adversary whose exact value V^{pi o nu} is within 5% of Algorithm 1's V-tilde, on the toy
// SA-MDP and on random ones; the unattacked V^pi shows there was something to learn. Both
// learned adversaries: SA-RL's (a score per state) and PA-AD's director (a direction over the
// victim's actions, with the finite actor).
void expect_ppo_learns_the_optimal_adversary(AdversaryKind kind) {
  struct Case {
    samdp::Samdp m;
    samdp::Policy pi;
  };
  std::vector<Case> cases;
  {
    samdp::SamdpModel toy =
        samdp::load_samdp(std::string(SA_RL_SOURCE_DIR) + "/config/samdp/toy3.yaml");
    toy.samdp.mdp.gamma = 0.95;  // shorter episodes; the adversary's problem is the same
    samdp::Policy pi(3, 2);
    // Stochastic, so that what the adversary shows matters in every state (no ties of
    // pi(.|s') within 0.3: PPO's sampled returns resolve gaps of that size in this budget).
    pi << 0.1, 0.9, 0.9, 0.1, 0.5, 0.5;
    cases.push_back({toy.samdp, pi});
  }
  Rng gen(5);
  while (cases.size() < 4) {
    samdp::Samdp m = test::random_samdp(gen, 5, 2, 0.9);
    const samdp::Policy pi = test::random_policy(gen, 5, 2);
    const Eigen::VectorXd v = samdp::evaluate_policy(m.mdp, pi).value;
    const Eigen::VectorXd vt = samdp::evaluate_under_optimal_adversary(m, pi).value;
    if ((v - vt).maxCoeff() > 0.5) cases.push_back({m, pi});  // an adversary worth learning
  }
  for (size_t c = 0; c < cases.size(); ++c) {
    const samdp::Samdp& m = cases[c].m;
    const samdp::Policy& pi = cases[c].pi;
    const int n = m.mdp.num_states;
    PpoConfig config;
    config.gamma = 1.0;  // the env turns discounting into termination
    config.steps_per_iteration = 2048;
    config.policy_lr = 1e-3;
    config.value_lr = 1e-3;
    envs::VectorEnv env(
        [&](const envs::EnvOptions&) {
          return std::make_unique<FiniteAdversaryEnv>(m, pi, 100000, kind);
        },
        8, static_cast<uint64_t>(c), 1);
    nn::ObservationFilter actor_filter(n, config.observation_clip),
        learner_filter(n, config.observation_clip);
    RolloutCollector collector(env, actor_filter, config.reward_clip);
    PpoLearner learner(n, env.action_size(), config, c);
    RewardScaler scaler(config.gamma);
    Rng rng(c + 100);
    const int iterations = 60;
    for (int it = 0; it < iterations; ++it) {
      std::vector<StepChunk> chunks{
          collector.collect_steps(learner.policy(), learner.value_function(), 256, rng)};
      const PpoBatch batch = learner_batch(chunks, 0, learner_filter, scaler, config);
      learner.update(batch, static_cast<double>(it) / iterations);
      actor_filter = learner_filter;
    }
    // The deterministic adversary: its mean at each one-hot state, as the actor normalizes it.
    FiniteAdversaryEnv probe(m, pi, 100000, kind);
    std::vector<int> nu(static_cast<size_t>(n));
    for (int s = 0; s < n; ++s) {
      nn::Matrix x = nn::Matrix::Zero(1, n);
      x(0, s) = 1;
      const nn::Matrix mean = learner.policy().mean.predict(learner_filter.normalize(x));
      nu[static_cast<size_t>(s)] = probe.shown_state(s, mean.row(0).transpose().cast<double>());
    }
    samdp::Policy composed(n, m.mdp.num_actions);
    for (int s = 0; s < n; ++s) composed.row(s) = pi.row(nu[static_cast<size_t>(s)]);
    const Eigen::VectorXd learned = samdp::evaluate_policy(m.mdp, composed).value;
    const Eigen::VectorXd best = samdp::evaluate_under_optimal_adversary(m, pi).value;
    const Eigen::VectorXd clean = samdp::evaluate_policy(m.mdp, pi).value;
    EXPECT_LE((learned - best).maxCoeff(), 0.05 * best.cwiseAbs().maxCoeff())
        << "case " << c << ": learned " << learned.transpose() << ", V-tilde " << best.transpose()
        << ", V^pi " << clean.transpose() << ", nu " << nu[0] << nu[1] << nu[2] << ", nu* "
        << samdp::evaluate_under_optimal_adversary(m, pi).adversary[0]
        << samdp::evaluate_under_optimal_adversary(m, pi).adversary[1]
        << samdp::evaluate_under_optimal_adversary(m, pi).adversary[2];
    EXPECT_GE((learned - best).minCoeff(), -1e-9);  // nothing beats nu*
  }
}

TEST(FiniteAdversaryEnv, PpoLearnsTheOptimalAdversaryOfFiniteSamdps) {
  expect_ppo_learns_the_optimal_adversary(AdversaryKind::kState);
}

// PA-AD's exact check (the strongest-attacks issue): the director-actor pair, trained by the
// same PPO code, reaches the optimal adversary's value too.
TEST(FiniteAdversaryEnv, PpoLearnsAnOptimalPaadDirectorOfFiniteSamdps) {
  expect_ppo_learns_the_optimal_adversary(AdversaryKind::kPolicy);
}

}  // namespace
}  // namespace sa_rl::algorithms
