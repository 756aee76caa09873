#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "input_error.h"
#include "sa_rl/algorithms/adversary_mdp.h"
#include "sa_rl/algorithms/atla.h"
#include "sa_rl/attacks/attack.h"
#include "sa_rl/attacks/paad.h"
#include "sa_rl/common/error.h"
#include "sa_rl/envs/env.h"

namespace sa_rl::algorithms {
namespace {

// The InputError's message contains `part`.
#define EXPECT_INPUT_ERROR(call, part)                                         \
  EXPECT_NE(test::input_error_of([&] { call; }).find(part), std::string::npos) \
      << test::input_error_of([&] { call; })

nn::Network mlp(int in, int hidden, int out, Rng& rng) {
  nn::Network n =
      nn::Network::mlp(in, {hidden}, out, nn::Activation::kTanh, nn::Activation::kIdentity);
  n.initialize_uniform(rng);
  return n;
}

const std::string kVictim = std::string(SA_RL_SOURCE_DIR) + "/test/fixtures/ppo_pendulum";
const std::string kTask = "InvertedPendulum-v2";

// The alternation: rounds of the agent's iterations then the adversary's; each policy's progress
// counts only its own iterations.
TEST(AtlaSchedule, AlternatesInRoundsAndCountsEachPolicysOwnIterations) {
  const AtlaSchedule one(3, 1, 1);
  ASSERT_EQ(one.phases(), 6);
  std::string order;
  for (long p = 0; p < one.phases(); ++p) order += one.role(p) == AtlaRole::kAgent ? 'A' : 'D';
  EXPECT_EQ(order, "ADADAD");
  EXPECT_EQ(one.total(AtlaRole::kAgent), 3);
  EXPECT_EQ(one.total(AtlaRole::kAdversary), 3);
  EXPECT_DOUBLE_EQ(one.progress(0), 0.0);
  EXPECT_DOUBLE_EQ(one.progress(1), 0.0);
  EXPECT_DOUBLE_EQ(one.progress(2), 1.0 / 3);
  EXPECT_DOUBLE_EQ(one.progress(5), 2.0 / 3);

  const AtlaSchedule uneven(2, 2, 3);
  order.clear();
  for (long p = 0; p < uneven.phases(); ++p)
    order += uneven.role(p) == AtlaRole::kAgent ? 'A' : 'D';
  EXPECT_EQ(order, "AADDDAADDD");
  // Before phase 7 (the 3rd of round 2, an adversary's): 2 + 2 agent, 3 + 0 adversary iterations.
  EXPECT_EQ(uneven.done_before(AtlaRole::kAgent, 7), 4);
  EXPECT_EQ(uneven.done_before(AtlaRole::kAdversary, 7), 3);
  EXPECT_DOUBLE_EQ(uneven.progress(7), 3.0 / 6);
  EXPECT_EQ(uneven.done_before(AtlaRole::kAgent, uneven.phases()), 4);
  EXPECT_EQ(uneven.done_before(AtlaRole::kAdversary, uneven.phases()), 6);
  EXPECT_THROW(uneven.role(10), std::out_of_range);
  EXPECT_THROW(AtlaSchedule(0, 1, 1), InputError);
}

TEST(AtlaConfig, ReadsBothPoliciesSettingsAndRefusesBadOnesNamingTheKey) {
  const AtlaConfig c = AtlaConfig::from_config(ConfigNode::from_string(
      "eps: 0.05\nagent_iterations: 2\nagent: {steps_per_iteration: 512, policy_lr: 4.0e-4, "
      "regularizer: sgld, kappa: 0.3}\nadversary: {policy_lr: 3.0e-3, entropy_coeff: 1.0e-5, "
      "clip: 0.4}\n",
      "atla.yaml"));
  EXPECT_DOUBLE_EQ(c.eps, 0.05);
  EXPECT_EQ(c.agent_iterations, 2);
  EXPECT_EQ(c.adversary_iterations, 1);
  EXPECT_EQ(c.agent.regularizer, Regularizer::kSgld);
  EXPECT_DOUBLE_EQ(c.agent.policy_lr, 4e-4);
  EXPECT_DOUBLE_EQ(c.adversary.policy_lr, 3e-3);
  EXPECT_DOUBLE_EQ(c.adversary.clip, 0.4);
  EXPECT_EQ(c.adversary.steps_per_iteration, 512) << "the agent's rollout size";
  const struct {
    std::string yaml, message;
  } bad[] = {
      {"eps: 0\nagent: {}\nadversary: {}\n", "atla.yaml: eps:"},
      {"eps: 0.1\nagent: {}\n", "expected both maps agent and adversary"},
      {"agent: {}\nadversary: {steps_per_iteration: 64}\n", "adversary.steps_per_iteration"},
      {"agent: {}\nadversary: {regularizer: convex}\n", "adversary.regularizer"},
      {"agent: {}\nadversary: {}\nrounds: 3\n", "rounds"},
      {"agent: {policy_lr: -1}\nadversary: {}\n", "agent.policy_lr"},
      {"agent: {}\nadversary: {}\nadversary_iterations: 0\n", "adversary_iterations"},
  };
  for (const auto& b : bad) {
    SCOPED_TRACE(b.yaml);
    EXPECT_INPUT_ERROR(AtlaConfig::from_config(ConfigNode::from_string(b.yaml, "atla.yaml")),
                       b.message);
  }
}

// The agent's view while it trains: inside the ball and the observation range, from samples of
// the adversary (not its mean), through the adversary's own filter; with the spread gone it is
// attack optimal's perturbation.
TEST(SampledAdversaryPerturbation, StaysInTheBallSamplesAndMatchesTheMeanWithoutSpread) {
  Rng init(5);
  GaussianPolicy adversary{mlp(4, 16, 4, init), {0.5f, 0, 0, 0}};
  nn::ObservationFilter filter(4, 10.0);
  nn::Matrix data(50, 4);
  for (Eigen::Index i = 0; i < data.size(); ++i)
    data.data()[i] = static_cast<float>(init.normal() * 3);
  filter.apply(data);
  filter.set_frozen(true);
  const double eps = 0.2;
  Rng rng(9);
  const Perturbation perturb = sampled_adversary_perturbation(adversary, &filter, eps, 1.0f, rng);
  nn::Matrix obs(64, 4);
  // Inside the clip range, as the agent's filter keeps its observations.
  for (Eigen::Index i = 0; i < obs.size(); ++i)
    obs.data()[i] = static_cast<float>(std::tanh(init.normal()));
  const nn::Matrix a = perturb(obs), b = perturb(obs);
  EXPECT_GT((a - b).cwiseAbs().maxCoeff(), 1e-3) << "two draws";
  for (Eigen::Index i = 0; i < obs.size(); ++i) {
    ASSERT_LE(std::abs(a.data()[i] - obs.data()[i]), eps + 1e-6);
    ASSERT_LE(std::abs(a.data()[i]), 1.0f);
  }
  adversary.log_std.assign(4, -100.0f);
  const nn::Matrix sharp = perturb(obs);
  attacks::Victim victim;
  victim.adversary = &adversary.mean;
  victim.adversary_filter = &filter;
  victim.clip = std::make_pair(-1.0f, 1.0f);
  const nn::Matrix optimal = attacks::make_attack("optimal")->perturb(obs, eps, victim, rng);
  EXPECT_LE((sharp - optimal).cwiseAbs().maxCoeff(), 1e-5);
  GaussianPolicy wrong{mlp(4, 8, 2, init), {0, 0}};
  EXPECT_INPUT_ERROR(sampled_adversary_perturbation(wrong, nullptr, eps, 1.0f, rng),
                     "one value per state entry");
}

// PA-ATLA's agent iterations: each observation is PA-AD's actor's perturbation of a sampled
// direction of the director (|delta_i| = eps or 0, within the clip range), the same as the
// actor's on that direction with the same draws; a director of the wrong shape is refused.
TEST(SampledDirectorPerturbation, IsPaadsActorOnASampledDirection) {
  Rng init(15);
  const nn::Network agent_mean = mlp(4, 16, 2, init);
  GaussianPolicy director{mlp(4, 16, 2, init), {0.3f, -0.2f}};
  nn::ObservationFilter filter(4, 10.0);
  nn::Matrix data(50, 4);
  for (Eigen::Index i = 0; i < data.size(); ++i)
    data.data()[i] = static_cast<float>(init.normal() * 2);
  filter.apply(data);
  filter.set_frozen(true);
  const double eps = 0.1;
  nn::Matrix obs(32, 4);
  for (Eigen::Index i = 0; i < obs.size(); ++i)
    obs.data()[i] = static_cast<float>(0.8 * std::tanh(init.normal()));
  Rng rng(21), same(21);
  const Perturbation perturb =
      sampled_director_perturbation(director, &filter, agent_mean, eps, 1.0f, rng);
  const nn::Matrix seen = perturb(obs);
  const nn::Matrix d = director.sample(filter.normalize(obs), same, nullptr);
  const nn::Matrix expected =
      attacks::paad_perturb(agent_mean, obs, d, eps, {}, attacks::PaadActorOptions{}, same)
          .cwiseMax(-1.0f)
          .cwiseMin(1.0f);
  EXPECT_EQ((seen - expected).cwiseAbs().maxCoeff(), 0.0f);
  int moved = 0;
  for (Eigen::Index i = 0; i < obs.size(); ++i) {
    const float delta = std::abs(seen.data()[i] - obs.data()[i]);
    ASSERT_TRUE(delta < 1e-6f || std::abs(delta - eps) < 1e-5f || std::abs(seen.data()[i]) == 1.0f)
        << delta;
    moved += delta > 1e-6f;
  }
  EXPECT_GT(moved, obs.size() / 2) << "the actor moves (almost) every entry by eps";
  GaussianPolicy wrong{mlp(4, 8, 4, init), {0, 0, 0, 0}};
  EXPECT_INPUT_ERROR(sampled_director_perturbation(wrong, nullptr, agent_mean, eps, 1.0f, rng),
                     "one value per action");
}

TEST(AtlaConfig, ReadsTheAdversaryKind) {
  const auto read = [](const std::string& kind) {
    return AtlaConfig::from_config(ConfigNode::from_string(
        "adversary_kind: " + kind + "\nagent:\n  steps_per_iteration: 64\nadversary:\n  epochs: 1\n",
        "a.yaml"));
  };
  EXPECT_EQ(AtlaConfig().adversary_kind, AdversaryKind::kState);
  EXPECT_EQ(read("paad").adversary_kind, AdversaryKind::kPolicy);
  EXPECT_EQ(read("sa_rl").adversary_kind, AdversaryKind::kState);
  EXPECT_INPUT_ERROR(read("pgd"), "adversary_kind");
}

// ATLA hands the adversary MDP a new victim each round: the episode under way goes on, its state
// in the new victim's normalization, and the steps are those of an MDP built on the new victim.
TEST(AdversaryMdp, ANewVictimTakesOverTheEpisodeUnderWay) {
  const auto old_victim = load_victim(kTask, {kVictim, 0.3, true});
  auto new_victim = std::make_shared<PolicySnapshot>(*old_victim);
  nn::ObservationFilter filter(4, 10.0);
  nn::Matrix data(20, 4);
  Rng rng(2);
  for (Eigen::Index i = 0; i < data.size(); ++i)
    data.data()[i] = static_cast<float>(rng.normal() * 0.2);
  filter.apply(data);
  filter.set_frozen(true);
  new_victim->policy.observation_filter = filter;
  new_victim->policy.log_std = {-3.0f};
  AdversaryMdp adversary(envs::make_env(kTask), old_victim, 0.3, true);
  adversary.reset(7);
  const Eigen::VectorXd a = Eigen::VectorXd::Constant(4, 0.5);
  adversary.step(a);  // the first step with the old victim; the reference steps it by hand
  auto reference = envs::make_env(kTask);
  const nn::Matrix start = reference->reset(7).transpose().cast<float>();
  const GaussianPolicy old_policy{old_victim->policy.network, old_victim->policy.log_std};
  const nn::Matrix seen =
      attacks::squashed_perturbation(old_victim->policy.observation_filter->normalize(start),
                                     a.transpose().cast<float>(), 0.3, {});
  const Eigen::VectorXd raw =
      reference->step(old_policy.mode(seen, nullptr).row(0).transpose().cast<double>()).observation;
  adversary.set_victim(new_victim);
  const nn::Matrix expected = filter.normalize(raw.transpose().cast<float>());
  EXPECT_EQ(adversary.observation(), expected.row(0).transpose().cast<double>());
  // From here on the new victim acts: the next step is the new victim's on that state.
  const GaussianPolicy new_policy{new_victim->policy.network, new_victim->policy.log_std};
  const nn::Matrix seen2 =
      attacks::squashed_perturbation(expected, a.transpose().cast<float>(), 0.3, {});
  const envs::StepResult r = adversary.step(a);
  const envs::StepResult t =
      reference->step(new_policy.mode(seen2, nullptr).row(0).transpose().cast<double>());
  EXPECT_EQ(r.reward, -t.reward);
  EXPECT_EQ(
      r.observation,
      filter.normalize(t.observation.transpose().cast<float>()).row(0).transpose().cast<double>());
  auto q = std::make_shared<PolicySnapshot>(*old_victim);
  q->policy.log_std = {0.0f, 0.0f};
  EXPECT_INPUT_ERROR(adversary.set_victim(q), "victim: expected a Gaussian policy");
}

}  // namespace
}  // namespace sa_rl::algorithms
