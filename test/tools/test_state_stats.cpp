// Runs state_stats as a user would, on the committed DDPG pendulum checkpoint.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "sa_rl/algorithms/collectors.h"
#include "sa_rl/algorithms/checkpoint.h"
#include "sa_rl/algorithms/off_policy.h"
#include "sa_rl/common/config.h"
#include "tool_runner.h"

namespace sa_rl {
namespace {

const std::string kCheckpoint = sa_rl::test::fixture("ddpg_pendulum_checkpoint");

TEST(StateStats, MeanAndStdOfTheStatesTheAgentVisits) {
  sa_rl::test::ScratchDir scratch("state_stats");
  std::filesystem::create_directories(scratch.path());
  const std::string out = (scratch.path() / "stats.yaml").string();
  const auto r = sa_rl::test::run_tool(
      TOOL_PATH, "--checkpoint " + kCheckpoint + " --episodes 3 --seed 5 --output " + out);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const ConfigNode y = ConfigNode::load_file(out);
  ASSERT_EQ(y["state_std"].size(), 4u);
  ASSERT_EQ(y["action_std"].size(), 1u);
  // The same episodes through the core: every state of 3 deterministic episodes.
  const algorithms::Checkpoint cp = algorithms::read_checkpoint(kCheckpoint);
  envs::VectorEnv env("InvertedPendulum-v2", 1, 5, 1);
  algorithms::DeterministicCollector collector(env);
  Rng unused(0);
  std::vector<std::vector<double>> states(4);
  int episodes = 0;
  while (episodes < 3) {
    const algorithms::StepChunk c =
        collector.collect_steps(cp.policy.policy.network, nullptr, false, 1, unused);
    for (int j = 0; j < 4; ++j) states[j].push_back(c.raw_observations(0, j));
    episodes += static_cast<int>(c.finished.size());
  }
  for (int j = 0; j < 4; ++j) {
    double m = 0, sq = 0;
    for (double v : states[j]) m += v;
    m /= states[j].size();
    for (double v : states[j]) sq += (v - m) * (v - m);
    const double sd = std::sqrt(sq / states[j].size());
    EXPECT_NEAR(y["state_std"][j].as_double(), sd, 1e-5 + 1e-5 * sd) << "dimension " << j;
    EXPECT_NEAR(y["state_mean"][j].as_double(), m, 1e-5 + 1e-5 * std::abs(m)) << j;
  }
  EXPECT_NE(r.out.find("mean return"), std::string::npos);
}

TEST(StateStats, BadInput) {
  auto r = sa_rl::test::run_tool(TOOL_PATH, "--episodes 3");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("--checkpoint"), std::string::npos) << r.out;
  r = sa_rl::test::run_tool(TOOL_PATH, "--checkpoint " + kCheckpoint + " --episodes 0");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("option --episodes: expected an integer in [1, 1000000]"), std::string::npos)
      << r.out;
  r = sa_rl::test::run_tool(TOOL_PATH, "--checkpoint " + kCheckpoint + " --env Hopper-v3");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("does not fit Hopper-v3"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace sa_rl
