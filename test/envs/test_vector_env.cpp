#include <gtest/gtest.h>

#include "sa_rl/common/rng.h"
#include "sa_rl/envs/vector_env.h"

namespace sa_rl::envs {
namespace {

Eigen::MatrixXd random_actions(Rng& rng, int n, int a) {
  Eigen::MatrixXd m(n, a);
  for (int i = 0; i < m.size(); ++i) m.data()[i] = rng.uniform(-1, 1);
  return m;
}

TEST(VectorEnv, EqualsSteppingTheCopiesOneByOne) {
  const int n = 5;
  VectorEnv venv("Hopper-v3", n, 42, 2);
  // The same copies by hand: copy i draws its episode seeds from Rng(42).split(i).
  std::vector<std::unique_ptr<Env>> envs;
  std::vector<Rng> seeds;
  for (int i = 0; i < n; ++i) {
    envs.push_back(make_env("Hopper-v3"));
    seeds.push_back(Rng(42).split(i));
  }
  Eigen::MatrixXd obs = venv.reset();
  for (int i = 0; i < n; ++i)
    EXPECT_EQ(Eigen::VectorXd(obs.row(i).transpose()), envs[i]->reset(seeds[i].next_u64()));
  Rng rng(7);
  int finished = 0;
  std::vector<double> returns(n, 0.0);
  for (int t = 0; t < 300; ++t) {
    const Eigen::MatrixXd actions = random_actions(rng, n, 3);
    const VectorStep vs = venv.step(actions);
    std::vector<int> ended;
    for (int i = 0; i < n; ++i) {
      StepResult r = envs[i]->step(actions.row(i).transpose());
      returns[i] += r.reward;
      ASSERT_EQ(vs.rewards(i), r.reward);
      ASSERT_EQ(vs.terminated[i] != 0, r.terminated);
      ASSERT_EQ(vs.truncated[i] != 0, r.truncated);
      if (r.terminated || r.truncated) {
        ASSERT_EQ(Eigen::VectorXd(vs.final_observations.row(i).transpose()), r.observation);
        r.observation = envs[i]->reset(seeds[i].next_u64());
        ended.push_back(i);
      }
      ASSERT_EQ(Eigen::VectorXd(vs.observations.row(i).transpose()), r.observation);
    }
    ASSERT_EQ(vs.finished.size(), ended.size());
    for (size_t k = 0; k < ended.size(); ++k) {
      EXPECT_EQ(vs.finished[k].env, ended[k]);
      EXPECT_DOUBLE_EQ(vs.finished[k].episode_return, returns[ended[k]]);
      returns[ended[k]] = 0;
      ++finished;
    }
  }
  EXPECT_GT(finished, 5);  // random actions make the hopper fall: auto-reset was exercised
}

TEST(VectorEnv, ThreadCountDoesNotChangeResults) {
  auto run = [](int threads) {
    VectorEnv venv("Walker2d-v3", 4, 3, threads);
    Rng rng(1);
    std::vector<double> trace;
    Eigen::MatrixXd obs = venv.reset();
    trace.assign(obs.data(), obs.data() + obs.size());
    for (int t = 0; t < 100; ++t) {
      const VectorStep s = venv.step(random_actions(rng, 4, 6));
      trace.insert(trace.end(), s.observations.data(),
                   s.observations.data() + s.observations.size());
      trace.insert(trace.end(), s.rewards.data(), s.rewards.data() + s.rewards.size());
    }
    return trace;
  };
  EXPECT_EQ(run(1), run(2));
}

TEST(VectorEnv, RejectsBadShapes) {
  VectorEnv venv("Reacher-v2", 3, 0, 1);
  venv.reset();
  EXPECT_THROW(venv.step(Eigen::MatrixXd::Zero(2, 2)), std::invalid_argument);
  EXPECT_THROW(venv.step(Eigen::MatrixXd::Zero(3, 3)), std::invalid_argument);
  Eigen::MatrixXd nan_action = Eigen::MatrixXd::Zero(3, 2);
  nan_action(1, 1) = std::nan("");
  EXPECT_THROW(venv.step(nan_action), std::invalid_argument);
}

}  // namespace
}  // namespace sa_rl::envs
