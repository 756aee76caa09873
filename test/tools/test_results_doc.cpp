// scripts/results_doc.py: the generated tables of docs/results.md are what the shipped sweeps
// give; a block edited by hand fails --check naming it, --write restores it, and a block naming
// a sweep that is not shipped is an error.

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "tool_runner.h"

namespace sa_rl::test {
namespace {

const std::string kTool = std::string("/usr/bin/python3 ") + TOOL_PATH;
const std::string kDoc = std::string(SA_RL_SOURCE_DIR) + "/docs/results.md";
const std::string kAgents = std::string(SA_RL_SOURCE_DIR) + "/models/agents";

std::string read(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(ResultsDoc, TheResultsTablesAreTheShippedSweeps) {
  const ToolResult r = run_tool(kTool, "--check " + kDoc);
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("all current"), std::string::npos) << r.out;
}

TEST(ResultsDoc, AnEditedBlockFailsTheCheckAndIsRewritten) {
  const ScratchDir dir("results_doc");
  std::filesystem::create_directories(dir.path());
  const std::string copy = dir.file("results.md");
  std::string text = read(kDoc);
  // One figure of the Breakout table changed by hand.
  const std::string row = "| dqn_breakout_seed0 | MinAtar/Breakout-v1 | dqn | 0.05 | 26.3";
  const size_t at = text.find(row);
  ASSERT_NE(at, std::string::npos);
  text.replace(at + row.size() - 4, 4, "99.9");
  std::ofstream(copy) << text;
  ToolResult r = run_tool(kTool, "--check " + copy + " --agents " + kAgents);
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_NE(r.out.find("block table3-breakout-2026-12-22 is not what its sweeps give"),
            std::string::npos)
      << r.out;
  r = run_tool(kTool, "--write " + copy + " --agents " + kAgents);
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(read(copy), read(kDoc));
  // A block naming a run that is not shipped.
  std::ofstream(copy) << "<!-- t: --table 3 runs no_such_run_seed0 -->\n| x |\n<!-- /t -->\n";
  r = run_tool(kTool, "--check " + copy + " --agents " + kAgents);
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_NE(r.out.find("t: no such sweep"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace sa_rl::test
