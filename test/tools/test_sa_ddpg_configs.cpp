// Runs scripts/sa_ddpg_configs.py: the committed SA-DDPG configs are what it writes from the DDPG
// configs and the measured state std, and on a task without configs yet (in a scratch tree) it
// writes ones the DDPG config loader takes, with the reference's eps and kappa.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <vector>

#include "sa_rl/algorithms/ddpg.h"
#include "sa_rl/common/atomic_file.h"
#include "sa_rl/common/config.h"
#include "tool_runner.h"

namespace sa_rl {
namespace {

test::ToolResult run(const std::string& args) {
  return test::run_tool("/usr/bin/python3 " + std::string(TOOL_PATH), args);
}

const std::string kConfig = std::string(SA_RL_SOURCE_DIR) + "/config";

// Every task with a measured state std: a hand edit of one of its three configs would make it
// differ from the others' settings or from the std.
TEST(SaDdpgConfigs, TheCommittedConfigsAreTheDdpgSettingsTheRegularizerAndTheMeasuredStd) {
  std::vector<std::string> envs;
  for (const auto& f : std::filesystem::directory_iterator(kConfig + "/state_stats"))
    if (f.path().extension() == ".yaml") envs.push_back(f.path().stem().string());
  for (const char* measured : {"Hopper-v3", "InvertedPendulum-v2", "Reacher-v2"})
    EXPECT_NE(std::find(envs.begin(), envs.end(), measured), envs.end()) << measured;
  for (const std::string& env : envs) {
    const test::ToolResult r = run("--check --env " + env);
    EXPECT_EQ(r.exit_code, 0) << env << ": " << r.out;
  }
}

TEST(SaDdpgConfigs, WritesATasksConfigsFromItsStateStats) {
  test::ScratchDir dir("sa_ddpg_configs");
  const std::filesystem::path root = dir.path() / "config";
  std::filesystem::create_directories(root / "ddpg");
  std::filesystem::create_directories(root / "state_stats");
  std::filesystem::copy_file(kConfig + "/ddpg/Walker2d-v3.yaml", root / "ddpg/Walker2d-v3.yaml");
  const std::string args = "--env Walker2d-v3 --config-dir " + root.string();
  // No state std measured yet: refused, saying how to measure it; nothing written.
  test::ToolResult r = run(args);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("state_stats --checkpoint RUN/best --env Walker2d-v3 --episodes 50"),
            std::string::npos)
      << r.out;
  EXPECT_FALSE(std::filesystem::exists(root / "sa_ddpg_sgld"));
  std::string std17 = "[", std6 = "[";
  for (int i = 0; i < 17; ++i) std17 += (i ? ", " : "") + std::to_string(0.5 + i);
  for (int i = 0; i < 6; ++i) std6 += (i ? ", " : "") + std::to_string(0.25 + i);
  std17 += "]";
  std6 += "]";
  write_file_atomically(
      (root / "state_stats/Walker2d-v3.yaml").string(),
      "# state_stats --checkpoint RUN/best --env Walker2d-v3 --episodes 50: a test\n"
      "state_mean: [0]\nstate_std: " +
          std17 + "\naction_std: " + std6 + "\n");
  r = run(args);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  struct Expected {
    const char* agent;
    algorithms::DdpgConfig::Regularizer regularizer;
    double kappa;
  };
  for (const Expected& e :
       {Expected{"ddpg", algorithms::DdpgConfig::Regularizer::kNone, 1.0},
        Expected{"sa_ddpg_sgld", algorithms::DdpgConfig::Regularizer::kSgld, 1000},
        Expected{"sa_ddpg_convex", algorithms::DdpgConfig::Regularizer::kConvex, 300}}) {
    SCOPED_TRACE(e.agent);
    const std::string path = (root / e.agent / "Walker2d-v3.yaml").string();
    const algorithms::DdpgConfig c =
        algorithms::DdpgConfig::from_config(ConfigNode::load_file(path));
    EXPECT_EQ(c.regularizer, e.regularizer);
    EXPECT_DOUBLE_EQ(c.kappa, e.kappa);
    ASSERT_EQ(c.state_std.size(), 17u);
    ASSERT_EQ(c.action_std.size(), 6u);
    EXPECT_FLOAT_EQ(c.state_std[16], 16.5f);
    EXPECT_FLOAT_EQ(c.action_std[5], 5.25f);
    EXPECT_DOUBLE_EQ(c.critic_lr, 1e-3);  // Walker2d's, from the DDPG config
    if (e.regularizer != algorithms::DdpgConfig::Regularizer::kNone) {
      EXPECT_DOUBLE_EQ(c.robust_eps, 0.05);
      EXPECT_EQ(c.eps_start_steps, 1000000);
    }
    const std::string text = read_file(path);
    EXPECT_NE(text.find("# state_stats --checkpoint RUN/best --env Walker2d-v3 --episodes 50: a "
                        "test\n"),
              std::string::npos)
        << "the std's provenance goes along: " << text;
  }
  // Written twice, the same files (the DDPG config's std block replaced, not appended).
  const std::string ddpg = read_file((root / "ddpg/Walker2d-v3.yaml").string());
  ASSERT_EQ(run(args).exit_code, 0);
  EXPECT_EQ(read_file((root / "ddpg/Walker2d-v3.yaml").string()), ddpg);
  EXPECT_EQ(run("--check " + args).exit_code, 0);
}

TEST(SaDdpgConfigs, AnUnknownTaskIsRefusedNamingTheKnownOnes) {
  const test::ToolResult r = run("--env HalfCheetah-v3 --check");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("--env: expected one of Ant-v3, Hopper-v3, InvertedPendulum-v2, "
                       "Reacher-v2, Walker2d-v3, got 'HalfCheetah-v3'"),
            std::string::npos)
      << r.out;
}

}  // namespace
}  // namespace sa_rl
