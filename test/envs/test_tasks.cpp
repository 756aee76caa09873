#include <gtest/gtest.h>

#include <cmath>

#include "sa_rl/common/error.h"
#include "sa_rl/common/rng.h"
#include "sa_rl/envs/env.h"
#include "sa_rl/envs/mujoco_env.h"

namespace sa_rl::envs {
namespace {

std::unique_ptr<MujocoEnv> make_mujoco(const std::string& name, EnvOptions options = {}) {
  std::unique_ptr<Env> env = make_env(name, options);
  return std::unique_ptr<MujocoEnv>(dynamic_cast<MujocoEnv*>(env.release()));
}

EnvOptions no_noise(bool contact_forces = true) {
  EnvOptions o;
  o.reset_noise_scale = 0;
  o.contact_forces = contact_forces;
  return o;
}

struct Structure {
  const char* name;
  int nq, nv, nu, nbody, njnt, ngeom, obs;
  double act_high, dt, total_mass;
  int max_steps;
};

// shared/specs/gym_mujoco_envs.md §10.
const Structure kStructures[] = {
    {"Hopper-v3", 6, 6, 3, 5, 6, 5, 11, 1.0, 0.008, 15.820013, 1000},
    {"Walker2d-v3", 9, 9, 6, 8, 9, 8, 17, 1.0, 0.008, 23.677137, 1000},
    {"HalfCheetah-v3", 9, 9, 6, 8, 9, 9, 17, 1.0, 0.05, 14.000000, 1000},
    {"Ant-v3", 15, 14, 8, 14, 9, 14, 111, 1.0, 0.05, 0.910880, 1000},
    {"Humanoid-v3", 24, 23, 17, 14, 18, 18, 376, 0.4, 0.015, 42.116030, 1000},
    {"InvertedPendulum-v2", 2, 2, 1, 3, 2, 3, 4, 3.0, 0.04, 15.490567, 1000},
    {"Reacher-v2", 4, 4, 2, 5, 4, 10, 11, 1.0, 0.02, 0.078452, 50},
};

TEST(Tasks, RegistryHasTheSevenMujocoTasksThenTheMinAtarGames) {
  const std::vector<std::string> names = registered_envs();
  ASSERT_EQ(names.size(), 7u + 10u);  // 5 MinAtar games x (full, minimal) action sets
  EXPECT_EQ(names[7], "MinAtar/Asterix-v0");
  for (const Structure& s : kStructures) {
    EXPECT_NE(std::find(names.begin(), names.end(), s.name), names.end()) << s.name;
  }
  try {
    make_env("Hopper-v9");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(
        std::string(e.what()).find("unknown environment 'Hopper-v9' (environments: Hopper-v3"),
        std::string::npos);
  }
}

TEST(Tasks, StructureMatchesTheSpec) {
  for (const Structure& s : kStructures) {
    SCOPED_TRACE(s.name);
    auto env = make_mujoco(s.name);
    const mjModel* m = env->model();
    EXPECT_EQ(m->nq, s.nq);
    EXPECT_EQ(m->nv, s.nv);
    EXPECT_EQ(m->nu, s.nu);
    EXPECT_EQ(m->nbody, s.nbody);
    EXPECT_EQ(m->njnt, s.njnt);
    EXPECT_EQ(m->ngeom, s.ngeom);
    EXPECT_EQ(env->observation_size(), s.obs);
    EXPECT_EQ(env->action_size(), s.nu);
    EXPECT_EQ(env->max_episode_steps(), s.max_steps);
    EXPECT_NEAR(env->dt(), s.dt, 1e-12);
    double mass = 0;
    for (int b = 0; b < m->nbody; ++b) mass += m->body_mass[b];
    EXPECT_NEAR(mass, s.total_mass, 1e-6);
    EXPECT_TRUE(env->action_high().isApproxToConstant(s.act_high));
    EXPECT_TRUE(env->action_low().isApproxToConstant(-s.act_high));
    EXPECT_EQ(env->reset(0).size(), s.obs);
    const auto start = make_mujoco(s.name, no_noise());
    start->reset(0);
    EXPECT_EQ(start->data()->ncon, 0);  // no contacts at qpos0
  }
  EXPECT_EQ(make_mujoco("Humanoid-v3")->model()->ntendon, 2);
}

TEST(Tasks, PerBodyMasses) {
  auto mass = [](const char* env, const char* body) {
    auto e = make_mujoco(env);
    return e->model()->body_mass[mj_name2id(e->model(), mjOBJ_BODY, body)];
  };
  EXPECT_NEAR(mass("Hopper-v3", "torso"), 3.665191, 1e-6);
  EXPECT_NEAR(mass("Hopper-v3", "thigh"), 4.057891, 1e-6);
  EXPECT_NEAR(mass("Hopper-v3", "leg"), 2.781357, 1e-6);
  EXPECT_NEAR(mass("Hopper-v3", "foot"), 5.315575, 1e-6);
  EXPECT_NEAR(mass("Walker2d-v3", "foot_left"), 3.166725, 1e-6);
  EXPECT_NEAR(mass("Ant-v3", "torso"), 0.3272492, 1e-7);
  EXPECT_NEAR(mass("Ant-v3", "aux_1"), 0.03915775, 1e-8);
  EXPECT_NEAR(mass("Humanoid-v3", "torso"), 8.907462, 1e-6);
  EXPECT_NEAR(mass("Humanoid-v3", "pelvis"), 6.616194, 1e-6);
  EXPECT_NEAR(mass("Humanoid-v3", "right_thigh"), 4.751751, 1e-6);
  EXPECT_NEAR(mass("InvertedPendulum-v2", "cart"), 10.471976, 1e-6);
  EXPECT_NEAR(mass("InvertedPendulum-v2", "pole"), 5.018592, 1e-6);
  EXPECT_NEAR(mass("Reacher-v2", "body0"), 0.03560472, 1e-8);
}

TEST(Tasks, InitialStates) {
  EXPECT_DOUBLE_EQ(make_mujoco("Hopper-v3", no_noise())->reset(0)(0), 1.25);
  EXPECT_DOUBLE_EQ(make_mujoco("Walker2d-v3", no_noise())->reset(0)(0), 1.25);
  EXPECT_DOUBLE_EQ(make_mujoco("HalfCheetah-v3", no_noise())->reset(0)(0), 0.0);
  const Eigen::VectorXd ant = make_mujoco("Ant-v3", no_noise())->reset(0);
  EXPECT_DOUBLE_EQ(ant(0), 0.75);
  EXPECT_DOUBLE_EQ(ant(1), 1.0);
  auto humanoid = make_mujoco("Humanoid-v3", no_noise());
  EXPECT_DOUBLE_EQ(humanoid->reset(0)(0), 1.4);
  double m = 0, cx = 0, cz = 0;
  for (int b = 0; b < humanoid->model()->nbody; ++b) {
    m += humanoid->model()->body_mass[b];
    cx += humanoid->model()->body_mass[b] * humanoid->data()->xipos[3 * b];
    cz += humanoid->model()->body_mass[b] * humanoid->data()->xipos[3 * b + 2];
  }
  EXPECT_NEAR(cx / m, 0.0149565, 1e-6);
  EXPECT_NEAR(cz / m, 0.945683, 1e-6);
  const Eigen::VectorXd reacher = make_mujoco("Reacher-v2", no_noise())->reset(0);
  EXPECT_NEAR(reacher(4), 0.1, 1e-12);   // target x
  EXPECT_NEAR(reacher(5), -0.1, 1e-12);  // target y
  EXPECT_NEAR(reacher.tail(3).norm(), 0.148661, 1e-6);
}

struct Rollout {
  const char* name;
  int steps;
  double ret;
  double ret_contact;  // with mj_rnePostConstraint (cfrc_ext observed)
};

// Zero actions from qpos0, no reset noise (§10; computed on libmujoco 2.2.2).
const Rollout kRollouts[] = {
    {"Hopper-v3", 141, 133.890021, 133.890021},     {"Walker2d-v3", 131, 121.942967, 121.942967},
    {"HalfCheetah-v3", 1000, -0.246373, -0.246373}, {"Ant-v3", 1000, 1000.000000, 993.173696},
    {"Humanoid-v3", 40, 206.143286, 200.123591},    {"InvertedPendulum-v2", 30, 30.0, 30.0},
    {"Reacher-v2", 50, -7.433034, -7.433034},
};

TEST(Tasks, ZeroActionEpisodesMatchTheSpec) {
  for (const Rollout& r : kRollouts) {
    for (bool contact : {false, true}) {
      SCOPED_TRACE(std::string(r.name) + (contact ? " with contact forces" : ""));
      auto env = make_mujoco(r.name, no_noise(contact));
      env->reset(0);
      const Eigen::VectorXd zero = Eigen::VectorXd::Zero(env->action_size());
      double ret = 0;
      int steps = 0;
      StepResult s;
      do {
        s = env->step(zero);
        ret += s.reward;
        ++steps;
      } while (!s.terminated && !s.truncated);
      EXPECT_EQ(steps, r.steps);
      // 1e-3: the spec's figures come from Gym's XML in global coordinates, ours are authored
      // in local ones; the compiled models differ by round-off, which a fall amplifies a little
      // (Hopper: 4e-4 over 141 steps).
      EXPECT_NEAR(ret, contact ? r.ret_contact : r.ret, 1e-3);
      EXPECT_EQ(s.truncated, r.steps == env->max_episode_steps());
      EXPECT_EQ(s.terminated, r.steps < env->max_episode_steps());
    }
  }
}

TEST(Tasks, SameSeedSameTrajectory) {
  for (const Structure& st : kStructures) {
    SCOPED_TRACE(st.name);
    auto run = [&](uint64_t seed) {
      auto env = make_env(st.name);
      Rng rng(seed + 100);
      std::vector<double> trace;
      Eigen::VectorXd obs = env->reset(seed);
      trace.assign(obs.data(), obs.data() + obs.size());
      for (int t = 0; t < 30; ++t) {
        Eigen::VectorXd a(env->action_size());
        for (int i = 0; i < a.size(); ++i) a(i) = rng.uniform(-1, 1) * env->action_high()(i);
        StepResult r = env->step(a);
        trace.insert(trace.end(), r.observation.data(),
                     r.observation.data() + r.observation.size());
        trace.push_back(r.reward);
        if (r.terminated || r.truncated) break;
      }
      return trace;
    };
    EXPECT_EQ(run(3), run(3));
    EXPECT_NE(run(3), run(4));
  }
}

TEST(Tasks, AResetAfterAnEpisodeEqualsAFreshEnv) {
  for (const Structure& st : kStructures) {
    SCOPED_TRACE(st.name);
    auto episode = [&](Env& env, uint64_t seed) {
      Rng rng(seed);
      Eigen::VectorXd obs = env.reset(seed);
      std::vector<double> trace(obs.data(), obs.data() + obs.size());
      for (int t = 0; t < 200; ++t) {
        Eigen::VectorXd a(env.action_size());
        for (int i = 0; i < a.size(); ++i) a(i) = rng.uniform(-1, 1) * env.action_high()(i);
        const StepResult r = env.step(a);
        trace.insert(trace.end(), r.observation.data(),
                     r.observation.data() + r.observation.size());
        if (r.terminated || r.truncated) break;
      }
      return trace;
    };
    auto used = make_env(st.name);
    episode(*used, 1);  // leaves contacts, warm starts and solver state behind
    auto fresh = make_env(st.name);
    EXPECT_EQ(episode(*used, 2), episode(*fresh, 2));
  }
}

TEST(Tasks, ResetNoiseDistributions) {
  auto hopper = make_mujoco("Hopper-v3");
  double max_dev = 0;
  for (int k = 0; k < 200; ++k) {
    hopper->reset(k);
    Eigen::VectorXd q = hopper->qpos();
    q(1) -= 1.25;
    max_dev = std::max({max_dev, q.cwiseAbs().maxCoeff(), hopper->qvel().cwiseAbs().maxCoeff()});
  }
  EXPECT_LE(max_dev, 5e-3);
  EXPECT_GT(max_dev, 4.5e-3);  // uniform on +-5e-3 reaches near the edge
  // HalfCheetah: qvel ~ 0.1 N(0, 1).
  auto cheetah = make_mujoco("HalfCheetah-v3");
  double sum2 = 0;
  int n = 0;
  for (int k = 0; k < 300; ++k) {
    cheetah->reset(k);
    sum2 += cheetah->qvel().squaredNorm();
    n += cheetah->model()->nv;
  }
  EXPECT_NEAR(std::sqrt(sum2 / n), 0.1, 0.01);
  // Reacher: goal inside the disc of radius 0.2, target velocity zero.
  auto reacher = make_mujoco("Reacher-v2");
  for (int k = 0; k < 100; ++k) {
    reacher->reset(k);
    EXPECT_LT(std::hypot(reacher->qpos()(2), reacher->qpos()(3)), 0.2);
    EXPECT_EQ(reacher->qvel()(2), 0.0);
    EXPECT_EQ(reacher->qvel()(3), 0.0);
    EXPECT_LE(reacher->qvel().head(2).cwiseAbs().maxCoeff(), 0.005);
  }
}

// Terminated on a hand-made state (qpos/qvel start from qpos0 and zero).
bool terminated_at(const char* name, std::vector<std::pair<int, double>> qpos,
                   std::vector<std::pair<int, double>> qvel = {}) {
  auto env = make_mujoco(name, no_noise());
  env->reset(0);
  Eigen::VectorXd q = env->qpos(), v = env->qvel();
  for (auto [i, x] : qpos) q(i) = x;
  for (auto [i, x] : qvel) v(i) = x;
  env->set_state(q, v);
  return env->terminated();
}

TEST(Tasks, TerminationRules) {
  const double nan = std::nan("");
  // Hopper: z > 0.7, |pitch| < 0.2, |qpos[2:]|, |qvel| < 100.
  EXPECT_FALSE(terminated_at("Hopper-v3", {}));
  EXPECT_FALSE(terminated_at("Hopper-v3", {{1, 0.71}, {2, 0.19}}));
  EXPECT_TRUE(terminated_at("Hopper-v3", {{1, 0.7}}));
  EXPECT_TRUE(terminated_at("Hopper-v3", {{2, 0.2}}));
  EXPECT_TRUE(terminated_at("Hopper-v3", {{2, -0.21}}));
  EXPECT_TRUE(terminated_at("Hopper-v3", {}, {{0, 100.0}}));
  EXPECT_FALSE(terminated_at("Hopper-v3", {}, {{0, 99.0}}));
  EXPECT_TRUE(terminated_at("Hopper-v3", {{1, nan}}));
  // Walker2d: 0.8 < z < 2, -1 < angle < 1.
  EXPECT_FALSE(terminated_at("Walker2d-v3", {}));
  EXPECT_TRUE(terminated_at("Walker2d-v3", {{1, 0.8}}));
  EXPECT_TRUE(terminated_at("Walker2d-v3", {{1, 2.0}}));
  EXPECT_TRUE(terminated_at("Walker2d-v3", {{2, 1.0}}));
  EXPECT_FALSE(terminated_at("Walker2d-v3", {{2, -0.99}}, {{0, 500.0}}));  // no velocity check
  // HalfCheetah and Reacher never end by themselves.
  EXPECT_FALSE(terminated_at("HalfCheetah-v3", {{1, -5.0}, {2, 3.0}}));
  EXPECT_FALSE(terminated_at("Reacher-v2", {{0, 3.0}}));
  // Ant: finite state and 0.2 <= z <= 1 (inclusive).
  EXPECT_FALSE(terminated_at("Ant-v3", {{2, 0.2}}));
  EXPECT_FALSE(terminated_at("Ant-v3", {{2, 1.0}}));
  EXPECT_TRUE(terminated_at("Ant-v3", {{2, 0.19}}));
  EXPECT_TRUE(terminated_at("Ant-v3", {{2, 1.01}}));
  // Humanoid: 1 < z < 2.
  EXPECT_FALSE(terminated_at("Humanoid-v3", {}));
  EXPECT_TRUE(terminated_at("Humanoid-v3", {{2, 1.0}}));
  EXPECT_TRUE(terminated_at("Humanoid-v3", {{2, 2.0}}));
  // InvertedPendulum: |angle| <= 0.2.
  EXPECT_FALSE(terminated_at("InvertedPendulum-v2", {{1, 0.2}}));
  EXPECT_TRUE(terminated_at("InvertedPendulum-v2", {{1, -0.21}}));
}

TEST(Tasks, HopperStandingStillEarnsTheHealthyBonus) {
  auto env = make_mujoco("Hopper-v3", no_noise());
  env->reset(0);
  const StepResult r = env->step(Eigen::VectorXd::Zero(3));
  EXPECT_EQ(env->reward_term_names(),
            (std::vector<std::string>{"forward", "healthy", "ctrl_cost"}));
  EXPECT_EQ(r.terms[1], 1.0);
  EXPECT_NEAR(r.terms[0], 0.0, 1e-3);  // barely moves in 8 ms
  EXPECT_EQ(r.terms[2], 0.0);
  EXPECT_NEAR(r.reward, 1.0, 1e-3);
  EXPECT_FALSE(r.terminated);
}

TEST(Tasks, RewardIsTheSumOfItsTermsAndControlCostUsesTheRawAction) {
  for (const Structure& st : kStructures) {
    SCOPED_TRACE(st.name);
    auto env = make_mujoco(st.name);
    env->reset(1);
    Rng rng(2);
    for (int t = 0; t < 20; ++t) {
      Eigen::VectorXd a(env->action_size());
      for (int i = 0; i < a.size(); ++i) a(i) = 3.0 * rng.uniform(-1, 1) * env->action_high()(i);
      const StepResult r = env->step(a);
      double total = 0;
      for (size_t k = 0; k < env->reward_term_names().size(); ++k) total += r.terms[k];
      EXPECT_NEAR(r.reward, total, 1e-9);
      if (r.terminated || r.truncated) break;
    }
  }
  // Humanoid with every action 5 (outside +-0.4): the cost is on the raw value, ctrl keeps it.
  auto humanoid = make_mujoco("Humanoid-v3", no_noise());
  humanoid->reset(0);
  const StepResult r = humanoid->step(Eigen::VectorXd::Constant(17, 5.0));
  EXPECT_NEAR(r.reward, -37.499989, 1e-5);
  EXPECT_NEAR(r.terms[2], -0.1 * 17 * 25, 1e-9);
  EXPECT_EQ(humanoid->data()->ctrl[0], 5.0);
}

TEST(Tasks, ReacherRewardUsesTheDistanceBeforeTheStep) {
  auto env = make_mujoco("Reacher-v2", no_noise());
  const Eigen::VectorXd obs = env->reset(0);
  const StepResult r = env->step(Eigen::Vector2d(0.5, -0.5));
  EXPECT_NEAR(r.terms[0], -obs.tail(3).norm(), 1e-12);
  EXPECT_NEAR(r.terms[0], -0.148661, 1e-6);
  EXPECT_NEAR(r.terms[1], -0.5, 1e-12);
}

TEST(Tasks, ObservationClipping) {
  // Hopper and Walker2d clip velocities to +-10.
  for (const char* name : {"Hopper-v3", "Walker2d-v3"}) {
    auto env = make_mujoco(name, no_noise());
    env->reset(0);
    Eigen::VectorXd v = env->qvel();
    v(0) = 50;
    v(1) = -50;
    v(3) = 3;
    env->set_state(env->qpos(), v);
    const Eigen::VectorXd obs = env->observation();
    const int off = env->model()->nq - 1;
    EXPECT_EQ(obs(off), 10.0);
    EXPECT_EQ(obs(off + 1), -10.0);
    EXPECT_EQ(obs(off + 3), 3.0);
  }
  // HalfCheetah does not clip.
  auto cheetah = make_mujoco("HalfCheetah-v3", no_noise());
  cheetah->reset(0);
  Eigen::VectorXd v = cheetah->qvel();
  v(0) = 50;
  cheetah->set_state(cheetah->qpos(), v);
  EXPECT_EQ(cheetah->observation()(8), 50.0);
  // Ant clips contact forces to +-1; they are zero without mj_rnePostConstraint.
  for (bool contact : {true, false}) {
    auto ant = make_mujoco("Ant-v3", no_noise(contact));
    ant->reset(0);
    double max_force = 0;
    for (int t = 0; t < 40; ++t) {
      const StepResult r = ant->step(Eigen::VectorXd::Constant(8, 1.0));
      max_force = std::max(max_force, r.observation.tail(84).cwiseAbs().maxCoeff());
      EXPECT_LE(r.observation.tail(84).cwiseAbs().maxCoeff(), 1.0);
      EXPECT_TRUE(r.observation.segment(27, 6).isZero());  // the world body's row
    }
    if (contact) {
      EXPECT_EQ(max_force, 1.0);  // the feet hit the floor hard enough to saturate
    } else {
      EXPECT_EQ(max_force, 0.0);
    }
  }
}

TEST(Tasks, BadActionsAreErrors) {
  auto env = make_env("Hopper-v3");
  env->reset(0);
  EXPECT_THROW(env->step(Eigen::VectorXd::Zero(2)), std::invalid_argument);
  Eigen::VectorXd a = Eigen::VectorXd::Zero(3);
  a(1) = std::nan("");
  EXPECT_THROW(env->step(a), std::invalid_argument);
  a(1) = INFINITY;
  EXPECT_THROW(env->step(a), std::invalid_argument);
  // The state was not touched: the episode goes on.
  EXPECT_NO_THROW(env->step(Eigen::VectorXd::Zero(3)));
  auto fresh = make_env("Hopper-v3");
  EXPECT_THROW(fresh->step(Eigen::VectorXd::Zero(3)), std::logic_error);  // no reset yet
}

TEST(Tasks, UnstableSimulationEndsTheEpisodeAsTruncated) {
  auto env = make_mujoco("Hopper-v3", no_noise());
  const Eigen::VectorXd first = env->reset(0);
  Eigen::VectorXd v = env->qvel();
  v(3) = std::nan("");
  env->set_state(env->qpos(), v);
  const StepResult r = env->step(Eigen::VectorXd::Zero(3));
  EXPECT_TRUE(r.truncated);
  EXPECT_FALSE(r.terminated);
  EXPECT_TRUE(r.observation.allFinite());
  EXPECT_THROW(env->step(Eigen::VectorXd::Zero(3)), std::logic_error);
  EXPECT_TRUE(env->reset(0).isApprox(first));  // and the env recovers on reset
}

TEST(Tasks, TimeLimitTruncates) {
  auto env = make_env("Reacher-v2");
  env->reset(0);
  StepResult r;
  for (int t = 0; t < 50; ++t) {
    ASSERT_FALSE(r.truncated);
    r = env->step(Eigen::VectorXd::Zero(2));
  }
  EXPECT_TRUE(r.truncated);
  EXPECT_FALSE(r.terminated);
}

}  // namespace
}  // namespace sa_rl::envs
