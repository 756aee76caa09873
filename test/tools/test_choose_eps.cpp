// Runs scripts/choose_eps.py as reproduce_table3.sh does, on hand-made DQN eps sweeps whose
// per-seed choices are known.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "sa_rl/common/atomic_file.h"
#include "tool_runner.h"

namespace sa_rl {
namespace {

using nlohmann::json;

// A sweep.json of `algorithm` on `env` at eps 0.01, 0.02, 0.05 whose seed chose `chosen`.
std::string write_sweep(const test::ScratchDir& dir, const std::string& run, json chosen,
                        const std::string& env = "MinAtar/Breakout-v1",
                        const std::string& algorithm = "dqn") {
  json results;
  for (const char* eps : {"0.01", "0.02", "0.05"}) results[eps] = {{"natural", {{"mean", 20.0}}}};
  const json s = {{"env", env},
                  {"algorithm", algorithm},
                  {"results", results},
                  {"eps_pgd10_loses_80_percent", chosen}};
  std::filesystem::create_directories(dir.path() / run);
  const std::string path = dir.file(run + "/sweep.json");
  write_file_atomically(path, s.dump());
  return path;
}

test::ToolResult choose(const std::string& args) {
  return test::run_tool("/usr/bin/python3 " + std::string(TOOL_PATH), args);
}

TEST(ChooseEps, TakesTheLargestOfTheSeedsChoicesAndSaysWhereEachCameFrom) {
  test::ScratchDir dir("choose_eps");
  const std::string a = write_sweep(dir, "dqn_breakout_seed0", 0.02);
  const std::string b = write_sweep(dir, "dqn_breakout_seed1", 0.05);
  const std::string out = dir.file("Breakout.txt");
  const test::ToolResult r = choose(a + " " + b + " --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("eps of MinAtar/Breakout-v1: 0.05 (dqn_breakout_seed0 0.02, "
                       "dqn_breakout_seed1 0.05)"),
            std::string::npos)
      << r.out;
  const std::string text = read_file(out);
  EXPECT_EQ(text.substr(0, text.find('\n')), "0.05");
  EXPECT_NE(text.find("# dqn_breakout_seed0: 0.02 (eps swept: 0.01 0.02 0.05; " + a + ")"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("# dqn_breakout_seed1: 0.05"), std::string::npos) << text;
  // One seed alone gives its own choice.
  ASSERT_EQ(choose(a + " --out " + out).exit_code, 0);
  EXPECT_EQ(read_file(out).substr(0, 5), "0.02\n");
}

TEST(ChooseEps, IsNoneWhenASeedNeverLosesEightyPercent) {
  test::ScratchDir dir("choose_eps_none");
  const std::string a = write_sweep(dir, "dqn_freeway_seed0", nullptr, "MinAtar/Freeway-v1");
  const std::string b = write_sweep(dir, "dqn_freeway_seed1", 0.3, "MinAtar/Freeway-v1");
  const std::string out = dir.file("Freeway.txt");
  const test::ToolResult r = choose(a + " " + b + " --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(read_file(out).substr(0, 5), "none\n");
  EXPECT_NE(read_file(out).find("# dqn_freeway_seed0: none"), std::string::npos);
}

TEST(ChooseEps, AnOverrideIsTheEpsAndTheFileKeepsTheRulesChoice) {
  test::ScratchDir dir("choose_eps_override");
  const std::string a = write_sweep(dir, "dqn_freeway_seed0", nullptr, "MinAtar/Freeway-v1");
  const std::string b = write_sweep(dir, "dqn_freeway_seed1", 0.02, "MinAtar/Freeway-v1");
  const std::string out = dir.file("Freeway.txt");
  test::ToolResult r = choose(a + " " + b + " --out " + out + " --override 0.4");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("eps of MinAtar/Freeway-v1: 0.4 (--override; the rule's: none; "
                       "dqn_freeway_seed0 none, dqn_freeway_seed1 0.02)"),
            std::string::npos)
      << r.out;
  const std::string text = read_file(out);
  EXPECT_EQ(text.substr(0, text.find("\n# dqn_freeway_seed0: none")),
            "0.4\n# --override 0.4; the rule's eps: none")
      << text;
  EXPECT_NE(text.find("# dqn_freeway_seed1: 0.02"), std::string::npos) << text;
  // Past 0.5 every image's ball holds the all-0.5 one: refused, the file left as it was.
  for (const char* bad : {"0.5", "0", "-0.1", "x"}) {
    SCOPED_TRACE(bad);
    r = choose(a + " --out " + out + " --override " + bad);
    EXPECT_EQ(r.exit_code, 2) << r.out;
    EXPECT_NE(r.out.find("argument --override: " + std::string(bad) +
                         ": expected a number with 0 < EPS < 0.5"),
              std::string::npos)
        << r.out;
    EXPECT_EQ(read_file(out), text);
  }
}

TEST(ChooseEps, RefusesSweepsItCannotChooseFromNamingThemAndWritesNothing) {
  test::ScratchDir dir("choose_eps_bad");
  const std::string a = write_sweep(dir, "dqn_breakout_seed0", 0.02);
  const std::string other = write_sweep(dir, "dqn_freeway_seed0", 0.3, "MinAtar/Freeway-v1");
  const std::string robust =
      write_sweep(dir, "sa_dqn_convex_breakout_seed0", 0.02, "MinAtar/Breakout-v1", "sa_dqn");
  const std::string out = dir.file("eps.txt");
  test::ToolResult r = choose(a + " " + other + " --out " + out);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("several envs (MinAtar/Breakout-v1, MinAtar/Freeway-v1)"), std::string::npos)
      << r.out;
  r = choose(a + " " + robust + " --out " + out);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find(robust + ": a sweep of 'sa_dqn', not of a vanilla DQN agent"),
            std::string::npos)
      << r.out;
  r = choose(dir.file("missing/sweep.json") + " --out " + out);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("choose_eps: " + dir.file("missing/sweep.json")), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(out));
  r = choose(a);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("--out"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace sa_rl
