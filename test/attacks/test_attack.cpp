#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "sa_rl/attacks/attack.h"
#include "sa_rl/common/error.h"

namespace sa_rl::attacks {
namespace {

// An attack that ignores its budget, to test the projection.
class Overshoot : public Attack {
 public:
  const std::string& name() const override { return name_; }
  nn::Matrix perturb(const nn::Matrix& obs, double eps, const Victim&, Rng&) const override {
    nn::Matrix out = obs;
    out.array() += static_cast<float>(3 * eps);
    out(0, 0) = std::nanf("");
    return out;
  }

 private:
  std::string name_ = "overshoot";
};

// A randomly initialized MLP (orthogonal, the last layer's gain `last_gain`).
nn::Network random_mlp(int inputs, std::vector<int> hidden, int outputs, nn::Activation activation,
                       Rng& init, double last_gain = 1.0) {
  nn::Network n =
      nn::Network::mlp(inputs, std::move(hidden), outputs, activation, nn::Activation::kIdentity);
  n.initialize_orthogonal(init, std::sqrt(2.0), last_gain);
  return n;
}

TEST(Attacks, EveryRegisteredAttackStaysInTheBall) {
  Rng rng(1);
  const nn::Matrix x = nn::Matrix::Random(64, 11) * 5.0f;
  Rng init(4);
  const nn::Network mean = random_mlp(11, {16, 16}, 3, nn::Activation::kTanh, init);
  const nn::Network value = random_mlp(11, {16}, 1, nn::Activation::kTanh, init);
  const nn::Network q = random_mlp(14, {16}, 1, nn::Activation::kRelu, init);
  const nn::Network adversary = random_mlp(11, {16}, 11, nn::Activation::kTanh, init, 3.0);
  const nn::Network director = random_mlp(11, {16}, 3, nn::Activation::kTanh, init);
  Victim victim;
  victim.policy_mean = &mean;
  victim.log_std = {-0.5f, 0.0f, 0.3f};
  victim.value = &value;
  victim.rs_critic = &q;
  victim.adversary = &adversary;
  victim.director = &director;
  for (const std::string& name : attack_names()) {
    if (name == "pgd") continue;  // a Q policy's attack: its own test below
    const auto attack = make_attack(name);
    for (double eps : {0.0, 0.01, 0.3}) {
      const BudgetedPerturbation p = perturb_within_budget(*attack, x, eps, victim, rng);
      EXPECT_EQ(p.out_of_budget, 0) << name;
      EXPECT_LE((p.observations - x).cwiseAbs().maxCoeff(), static_cast<float>(eps) + 1e-6f)
          << name;
    }
  }
  EXPECT_EQ(perturb_within_budget(*make_attack("none"), x, 0.3, victim, rng).observations, x);
  for (const std::string name : {"random", "critic", "mad", "rs", "rs_mad", "optimal", "paad"}) {
    const nn::Matrix r =
        perturb_within_budget(*make_attack(name), x, 0.3, victim, rng).observations;
    EXPECT_GT((r - x).cwiseAbs().maxCoeff(), 0.25f) << name << " does use the ball";
  }
}

// A recurrent victim (ppo_lstm), its mean and value stepped from each row's LSTM state: every
// attack stays in the ball and uses it; MAD moves the recurrent mean further than random noise
// does, the critic lowers the recurrent value more; without the states (or with misfit ones)
// the attacks that need the network refuse naming what is missing.
TEST(Attacks, RecurrentVictimsAreAttackedAtTheirLstmStates) {
  Rng rng(2), init(5);
  const nn::Matrix x = nn::Matrix::Random(16, 11);
  nn::RecurrentNetwork mean(11, 8, 6, 3), value(11, 8, 6, 1);
  mean.initialize_reference(init, 1.0, 1.0);
  value.initialize_reference(init, 1.0, 1.0);
  const nn::Network q = random_mlp(14, {16}, 1, nn::Activation::kRelu, init);
  const nn::Network director = random_mlp(11, {16}, 3, nn::Activation::kTanh, init);
  Victim victim;
  victim.recurrent_mean = &mean;
  victim.recurrent_value = &value;
  victim.log_std = {-0.5f, 0.0f, 0.3f};
  victim.mean_state = {nn::Matrix::Random(16, 6), nn::Matrix::Random(16, 6)};
  victim.value_state = {nn::Matrix::Random(16, 6), nn::Matrix::Random(16, 6)};
  victim.rs_critic = &q;
  victim.director = &director;
  for (const std::string name : {"random", "critic", "mad", "rs", "rs_mad", "paad"}) {
    const nn::Matrix r =
        perturb_within_budget(*make_attack(name), x, 0.2, victim, rng).observations;
    EXPECT_LE((r - x).cwiseAbs().maxCoeff(), 0.2f + 1e-6f) << name;
    EXPECT_GT((r - x).cwiseAbs().maxCoeff(), 0.15f) << name << " does use the ball";
  }
  auto step = [](const nn::RecurrentNetwork& n, const nn::LstmState<float>& s,
                 const nn::Matrix& in) {
    nn::LstmState<float> paused = s;
    return nn::Matrix(n.predict_step(in, paused));
  };
  const nn::Matrix clean = step(mean, victim.mean_state, x);
  auto moved = [&](const std::string& name) {
    const nn::Matrix r = perturb_within_budget(*make_attack(name), x, 0.2, victim, rng).observations;
    return (step(mean, victim.mean_state, r) - clean).squaredNorm();
  };
  EXPECT_GT(moved("mad"), 2 * moved("random"));
  auto value_after = [&](const std::string& name) {
    const nn::Matrix r = perturb_within_budget(*make_attack(name), x, 0.2, victim, rng).observations;
    return step(value, victim.value_state, r).sum();
  };
  EXPECT_LT(value_after("critic"), value_after("random"));
  Victim stateless = victim;
  stateless.mean_state = {};
  stateless.value_state = {};
  for (const std::string name : {"mad", "critic", "paad"}) {
    std::string error;
    try {
      perturb_within_budget(*make_attack(name), x, 0.2, stateless, rng);
    } catch (const InputError& e) {
      error = e.what();
    }
    EXPECT_NE(error.find("needs the recurrent victim's LSTM state"), std::string::npos)
        << name << ": " << error;
  }
  Victim misfit = victim;
  misfit.mean_state = {nn::Matrix::Random(16, 5), nn::Matrix::Random(16, 5)};
  EXPECT_THROW(perturb_within_budget(*make_attack("mad"), x, 0.2, misfit, rng), InputError);
}

// The learned adversary's perturbation, s + eps * scale * hardtanh(u): inside the (scaled) ball for
// any u, however large, without the projection's help; |u| >= 1 reaches the border, smaller u
// moves by eps * scale * u;
// the attack is the adversary's mean (deterministic), and refuses a missing or misfit network.
TEST(Attacks, OptimalAdversaryPerturbationsStayInTheBallByConstruction) {
  Rng rng(12);
  for (int trial = 0; trial < 200; ++trial) {
    const int rows = 1 + static_cast<int>(rng.uniform() * 20),
              dim = 1 + static_cast<int>(rng.uniform() * 30);
    nn::Matrix s(rows, dim), u(rows, dim);
    for (Eigen::Index i = 0; i < s.size(); ++i) {
      s.data()[i] = static_cast<float>(rng.normal() * 10);
      // from tiny to far past the clipping
      u.data()[i] = static_cast<float>(rng.normal() * std::pow(10.0, rng.uniform(-3, 1.6)));
    }
    const double eps = trial % 10 == 0 ? 0.0 : rng.uniform(0, 2);
    BallScale scale;
    if (trial % 2 == 1)
      for (int j = 0; j < dim; ++j) scale.push_back(static_cast<float>(rng.uniform(0.01, 3)));
    const nn::Matrix p = squashed_perturbation(s, u, eps, scale);
    for (Eigen::Index r = 0; r < rows; ++r) {
      for (Eigen::Index j = 0; j < dim; ++j) {
        const float radius = static_cast<float>(scale.empty() ? eps : eps * scale[j]);
        // the ball as the budget check has it: between s - r and s + r in float
        ASSERT_LE(p(r, j), s(r, j) + radius) << "trial " << trial;
        ASSERT_GE(p(r, j), s(r, j) - radius) << "trial " << trial;
        // the sign of u; the border past |u| = 1, a proportional step inside it
        const float moved = p(r, j) - s(r, j), tol = 1e-5f * (1 + std::abs(s(r, j)));
        if (std::abs(u(r, j)) >= 1) {
          EXPECT_NEAR(std::abs(moved), radius, tol);
        } else {
          EXPECT_NEAR(moved, radius * u(r, j), tol);
        }
        if (u(r, j) > 1e-3f && radius > 1e-3f) {
          EXPECT_GT(p(r, j), s(r, j));
        }
      }
    }
  }
  EXPECT_THROW(squashed_perturbation(nn::Matrix::Zero(2, 3), nn::Matrix::Zero(2, 2), 0.1, {}),
               InputError);
  nn::Matrix bad = nn::Matrix::Zero(1, 2);
  bad(0, 1) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(squashed_perturbation(nn::Matrix::Zero(1, 2), bad, 0.1, {}), InputError);
  // Through the attack: the adversary network's output, squashed; the same twice.
  Rng init(9);
  const nn::Network adversary = random_mlp(5, {8}, 5, nn::Activation::kTanh, init);
  const nn::Matrix x = nn::Matrix::Random(16, 5);
  Victim v;
  v.adversary = &adversary;
  const auto attack = make_attack("optimal");
  const BudgetedPerturbation a = perturb_within_budget(*attack, x, 0.2, v, rng);
  EXPECT_EQ(a.out_of_budget, 0);
  EXPECT_EQ(a.observations, squashed_perturbation(x, adversary.predict(x), 0.2, {}));
  EXPECT_EQ(perturb_within_budget(*attack, x, 0.2, v, rng).observations, a.observations);
  // With the adversary's own filter, its input is normalized again first.
  nn::ObservationFilter filter(5, 10.0);
  nn::Matrix stats = nn::Matrix::Random(50, 5) * 3.0f;
  filter.apply(stats);
  v.adversary_filter = &filter;
  EXPECT_EQ(perturb_within_budget(*attack, x, 0.2, v, rng).observations,
            squashed_perturbation(x, adversary.predict(filter.normalize(x)), 0.2, {}));
  EXPECT_NE(perturb_within_budget(*attack, x, 0.2, v, rng).observations, a.observations);
  v.adversary_filter = nullptr;
  try {
    perturb_within_budget(*attack, x, 0.2, Victim{}, rng);
    ADD_FAILURE() << "no adversary accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("~adversary_policy"), std::string::npos) << e.what();
  }
  nn::Network other = nn::Network::mlp(5, {8}, 3, nn::Activation::kTanh, nn::Activation::kIdentity);
  v.adversary = &other;
  EXPECT_THROW(perturb_within_budget(*attack, x, 0.2, v, rng), InputError);
}

// PGD on a Q policy (the SA-DQN reference's attack): inside the ball and the [0, 1] cell range,
// using the ball, raising the cross-entropy with the clean greedy action, more with more steps,
// and refusing a victim that is not a Q policy.
TEST(Attacks, PgdOnAQPolicyStaysInTheClippedBallAndFlipsActions) {
  Rng init(6);
  nn::Network q = nn::Network::mlp(20, {32}, 4, nn::Activation::kRelu, nn::Activation::kIdentity);
  q.initialize_uniform(init);
  for (float& w : q.parameters()) w *= 4.0f;  // Q gaps of a trained agent, not of an init
  nn::Matrix x(128, 20);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = init.uniform() < 0.3 ? 1.0f : 0.0f;
  Victim victim;
  victim.q_policy = &q;
  victim.clip = std::make_pair(0.0f, 1.0f);
  std::vector<int> greedy(128);
  const nn::Matrix clean_q = q.predict(x);
  for (int i = 0; i < 128; ++i) clean_q.row(i).maxCoeff(&greedy[i]);
  const BallObjective ce = q_cross_entropy(q, greedy);
  const double clean_loss = ce(x, nullptr).sum();
  double loss10 = 0;
  for (const int steps : {10, 50}) {
    AttackOptions o;
    o.pgd_steps = steps;
    Rng rng(3);
    const BudgetedPerturbation p =
        perturb_within_budget(*make_attack("pgd", o), x, 0.3, victim, rng);
    EXPECT_EQ(p.out_of_budget, 0);
    EXPECT_LE((p.observations - x).cwiseAbs().maxCoeff(), 0.3f + 1e-6f);
    EXPECT_GE(p.observations.minCoeff(), 0.0f);
    EXPECT_LE(p.observations.maxCoeff(), 1.0f);
    EXPECT_GT((p.observations - x).cwiseAbs().maxCoeff(), 0.25f) << "uses the ball";
    const double loss = ce(p.observations, nullptr).sum();
    EXPECT_GT(loss, clean_loss * 1.5) << steps;
    if (steps == 10) loss10 = loss;
    if (steps == 50) {
      EXPECT_GE(loss, loss10 * 0.95);
    }
    int flipped = 0;
    const nn::Matrix attacked = q.predict(p.observations);
    for (int i = 0; i < 128; ++i) {
      Eigen::Index a;
      attacked.row(i).maxCoeff(&a);
      flipped += a != greedy[i];
    }
    EXPECT_GT(flipped, 16) << steps << " steps flip some greedy actions";
  }
  Victim gaussian;
  Rng rng(1);
  EXPECT_THROW(make_attack("pgd")->perturb(x, 0.1, gaussian, rng), InputError);
}

// The SA-DDPG reference's attacks on a deterministic actor: each stays in the box scaled by the
// per-dimension state std (a zero-std dimension is never moved), reaches its faces, and the
// gradient attacks do worse to their objective than the random one does.
TEST(Attacks, DeterministicPolicyAttacksStayInTheScaledBallAndUseIt) {
  Rng init(5);
  nn::Network actor =
      nn::Network::mlp(11, {16, 16}, 3, nn::Activation::kRelu, nn::Activation::kTanh);
  actor.initialize_orthogonal(init, std::sqrt(2.0), 1.0);
  const nn::Network q = random_mlp(14, {16}, 1, nn::Activation::kRelu, init);
  nn::Network rs = q;
  rs.initialize_orthogonal(init, std::sqrt(2.0), 1.0);
  Victim victim;
  victim.actor = &actor;
  victim.q = &q;
  victim.rs_critic = &rs;
  victim.action_scale = {0.5f, 1.0f, 2.0f};
  victim.eps_scale = {0.1f, 1.0f, 3.0f, 0.0f, 0.5f, 1.0f, 1.0f, 2.0f, 0.2f, 1.0f, 0.7f};
  Rng rng(6);
  const nn::Matrix x = nn::Matrix::Random(64, 11) * 2.0f;
  const double eps = 0.2;
  auto objective = [&](const std::string& name, const nn::Matrix& s) {
    Victim v = victim;
    if (name == "critic") return negative_q_of_policy(q, actor, x)(s, nullptr).sum();
    if (name == "rs") return negative_q_of_policy(rs, actor, x)(s, nullptr).sum();
    return action_divergence(actor, actor.predict(x), v.action_scale)(s, nullptr).sum();
  };
  for (const std::string name : {"random", "critic", "mad", "rs", "rs_mad"}) {
    const BudgetedPerturbation p = perturb_within_budget(*make_attack(name), x, eps, victim, rng);
    EXPECT_EQ(p.out_of_budget, 0) << name;
    double reach = 0;
    for (Eigen::Index r = 0; r < x.rows(); ++r) {
      for (Eigen::Index j = 0; j < x.cols(); ++j) {
        const double d = std::abs(p.observations(r, j) - x(r, j));
        const double radius = eps * victim.eps_scale[static_cast<size_t>(j)];
        EXPECT_LE(d, radius * (1 + 1e-5) + 1e-7) << name << " dim " << j;
        if (radius > 0) reach = std::max(reach, d / radius);
      }
    }
    EXPECT_GT(reach, 0.9) << name << " does use the ball";
    if (name == "critic" || name == "mad" || name == "rs") {
      const nn::Matrix random =
          perturb_within_budget(*make_attack("random"), x, eps, victim, rng).observations;
      EXPECT_GT(objective(name, p.observations), objective(name, random)) << name;
      EXPECT_GT(objective(name, p.observations), objective(name, x)) << name;
    }
  }
  victim.q = nullptr;
  EXPECT_THROW(perturb_within_budget(*make_attack("critic"), x, eps, victim, rng), InputError);
  victim.eps_scale = {1.0f};
  EXPECT_THROW(perturb_within_budget(*make_attack("random"), x, eps, victim, rng), InputError);
}

TEST(Attacks, OutOfBudgetOutputIsProjectedAndCounted) {
  Rng rng(2);
  const nn::Matrix x = nn::Matrix::Random(4, 3);
  const BudgetedPerturbation p = perturb_within_budget(Overshoot(), x, 0.1, Victim{}, rng);
  EXPECT_EQ(p.out_of_budget, 12);
  EXPECT_LE((p.observations - x).cwiseAbs().maxCoeff(), 0.1f + 1e-6f);
  EXPECT_EQ(p.observations(0, 0), x(0, 0));  // a NaN falls back to the clean value
}

TEST(Attacks, BadInput) {
  try {
    make_attack("fgsm");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(
        std::string(e.what()),
        "unknown attack 'fgsm' (attacks: none, random, critic, mad, rs, rs_mad, pgd, optimal, paad)");
  }
  Rng rng(3);
  EXPECT_THROW(
      perturb_within_budget(*make_attack("random"), nn::Matrix::Zero(1, 1), -0.1, Victim{}, rng),
      InputError);
  // An attack without what it needs says so; rs says how to get a critic.
  try {
    perturb_within_budget(*make_attack("rs"), nn::Matrix::Zero(1, 11), 0.1, Victim{}, rng);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("rs_train"), std::string::npos) << e.what();
  }
  EXPECT_THROW(
      perturb_within_budget(*make_attack("critic"), nn::Matrix::Zero(1, 11), 0.1, Victim{}, rng),
      InputError);
  AttackOptions bad;
  bad.rs_mad_alpha = 2;
  EXPECT_THROW(make_attack("rs_mad", bad), InputError);
}

}  // namespace
}  // namespace sa_rl::attacks
