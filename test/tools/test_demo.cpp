// The README's first command: scripts/demo.sh (what ./sarl demo runs) end to end on a short
// setting. It exits 0 after a successful run, with its table, video frame and result files, and
// non-zero on a real failure (here: a step that outlives DEMO_TIMEOUT).

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "tool_runner.h"

namespace sa_rl::test {
namespace {

namespace fs = std::filesystem;

const std::string kDemo = std::string(SA_RL_SOURCE_DIR) + "/scripts/demo.sh";

TEST(Demo, AShortDemoExitsZeroAndWritesItsTableVideoAndResults) {
  const ScratchDir scratch("demo");
  const ToolResult r = run_tool(
      "DEMO_ITERATIONS=2 DEMO_EPISODES=1 DEMO_TIMEOUT=300 bash " + kDemo, scratch.path().string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("4. results"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Whole demo:"), std::string::npos) << r.out;
  for (const char* file : {"summary.md", "summary.png", "rs_side_by_side.png", "commands.txt",
                           "pendulum_checkpoint/state.json",
                           "ppo_hopper_seed2/rs/summary.json",
                           "sa_ppo_sgld_hopper_seed2/mad/summary.json"})
    EXPECT_TRUE(fs::exists(scratch.path() / file)) << file;
  std::ifstream table(scratch.file("summary.md"));
  std::stringstream text;
  text << table.rdbuf();
  EXPECT_NE(text.str().find("SA-PPO (SGLD)"), std::string::npos) << text.str();
}

TEST(Demo, AStepThatFailsMakesTheDemoFail) {
  const ScratchDir scratch("demo_fail");
  const ToolResult r = run_tool("DEMO_ITERATIONS=50 DEMO_TIMEOUT=2 bash " + kDemo,
                                scratch.path().string());
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_NE(r.out.find("did not finish within 2 s"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace sa_rl::test
