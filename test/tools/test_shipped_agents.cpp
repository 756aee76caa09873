// Runs scripts/shipped_agents.py: the results' tables (docs/results.md) of shipped agents are the manifest's, and
// the tables of a hand-made manifest have the rows, eps and figures it implies.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "sa_rl/common/atomic_file.h"
#include "tool_runner.h"

namespace sa_rl {
namespace {

using nlohmann::json;

test::ToolResult shipped_agents(const std::string& args) {
  return test::run_tool("/usr/bin/python3 " + std::string(TOOL_PATH), args);
}

TEST(ShippedAgentsTable, TheReadmesTablesAreTheManifests) {
  const test::ToolResult r =
      shipped_agents("--readme " + std::string(SA_RL_SOURCE_DIR) + "/docs/results.md --check");
  EXPECT_EQ(r.exit_code, 0) << r.out;
}

// One agent's manifest entry with its results per eps: rows of (eps, natural, best attack's mean,
// its name, certificate).
json entry(const std::string& env, const std::string& algorithm,
           const std::vector<std::tuple<std::string, double, double, std::string, double>>& rows) {
  json results;
  for (const auto& [eps, natural, best, attack, cert] : rows)
    results[eps] = {{"natural", natural},
                    {"best_attack", {{"attack", attack}, {"mean", best}}},
                    {"certificate", cert}};
  return {{"env", env}, {"algorithm", algorithm}, {"results", results}};
}

TEST(ShippedAgentsTable, RowsAreAtTheEnvsMostSweptEpsPerFamily) {
  test::ScratchDir dir("shipped_agents");
  std::filesystem::create_directories(dir.path());
  json manifest;
  // Breakout: DQN swept on a grid, the robust agent at 0.05 only: 0.05 is the most swept.
  manifest["dqn_breakout_seed0"] =
      entry("MinAtar/Breakout-v1", "dqn",
            {{"0.02", 26.3, 3.7, "pgd50", 0.0}, {"0.05", 26.3, 1.74, "pgd10", 0.0}});
  manifest["sa_dqn_convex_breakout_seed0"] =
      entry("MinAtar/Breakout-v1", "sa_dqn_convex", {{"0.05", 27.7, 28.7, "pgd50", 0.934}});
  // Freeway: one agent, a tie between its eps: the largest.
  manifest["dqn_freeway_seed0"] = entry("MinAtar/Freeway-v1", "dqn",
                                        {{"0.1", 47.9, 27.0, "pgd50", 0.0},
                                         {"0.4", 47.9, 5.08, "pgd50", 0.0},
                                         {"0.2", 47.9, 18.6, "pgd50", 0.0}});
  manifest["ddpg_hopper_seed0"] =
      entry("Hopper-v3", "ddpg", {{"0.075", 3229.4, 1499.8, "rs", 2.934}});
  manifest["ppo_hopper_seed2"] =
      entry("Hopper-v3", "ppo", {{"0.075", 3358.5, 147.4, "rs_mad", 56.43}});
  const std::string path = dir.file("manifest.json");
  write_file_atomically(path, manifest.dump());

  const test::ToolResult r = shipped_agents("--manifest " + path);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  for (const char* row :
       {"| `ppo_hopper_seed2` | Hopper-v3 | ppo | 0.075 | 3358.5 | 147.4 (RS+MAD) | 56.43 |",
        "| `ddpg_hopper_seed0` | Hopper-v3 | ddpg | 0.075 | 3229.4 | 1499.8 (RS) | 2.934 |",
        "| `dqn_breakout_seed0` | MinAtar/Breakout-v1 | dqn | 0.05 | 26.3 | 1.74 (PGD-10) | 0.000 "
        "|",
        "| `sa_dqn_convex_breakout_seed0` | MinAtar/Breakout-v1 | sa_dqn_convex | 0.05 | 27.7 | "
        "28.7 "
        "(PGD-50) | 0.934 |",
        "| `dqn_freeway_seed0` | MinAtar/Freeway-v1 | dqn | 0.4 | 47.9 | 5.08 (PGD-50) | 0.000 |"})
    EXPECT_NE(r.out.find(row), std::string::npos) << row << "\n" << r.out;
  // A family per table, each agent once; the vanilla agent before the robust one of its env.
  EXPECT_NE(r.out.find("PPO family (Table 1), 1 agents"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("DQN family (Table 3; eps in [0, 1] pixel units), 3 agents"),
            std::string::npos)
      << r.out;
  EXPECT_LT(r.out.find("`dqn_breakout_seed0`"), r.out.find("`sa_dqn_convex_breakout_seed0`"));
  EXPECT_LT(r.out.find("KL certificate"), r.out.find("l2 action certificate"));

  // A README whose block is stale fails --check, is rewritten, then passes; the text around the
  // block is kept.
  const std::string readme = dir.file("README.md");
  write_file_atomically(
      readme, "before\n<!-- shipped-agents -->\nold rows\n<!-- /shipped-agents -->\nafter\n");
  const std::string args = "--manifest " + path + " --readme " + readme;
  const test::ToolResult stale = shipped_agents(args + " --check");
  EXPECT_EQ(stale.exit_code, 1) << stale.out;
  EXPECT_NE(stale.out.find("is not the manifest's"), std::string::npos) << stale.out;
  ASSERT_EQ(shipped_agents(args).exit_code, 0);
  const std::string text = read_file(readme);
  EXPECT_EQ(text.find("old rows"), std::string::npos) << text;
  EXPECT_EQ(text.substr(0, 7), "before\n");
  EXPECT_EQ(text.substr(text.size() - 6), "after\n");
  EXPECT_NE(text.find(r.out), std::string::npos) << text;
  EXPECT_EQ(shipped_agents(args + " --check").exit_code, 0);
  // No block: refused.
  write_file_atomically(readme, "no block\n");
  EXPECT_NE(shipped_agents(args + " --check").exit_code, 0);
}

}  // namespace
}  // namespace sa_rl
