// Runs scripts/results_table.py as a user would on hand-made sweep.json files whose ratios are
// known: per-run rows, PPO medians, and agents grouped by run name without the seed.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "sa_rl/common/atomic_file.h"
#include "tool_runner.h"

namespace sa_rl {
namespace {

using nlohmann::json;

json attack(double mean) { return {{"mean", mean}, {"std", 1.0}}; }

// A sweep.json at eps 0.05 whose every attack but the best one scores `natural`.
std::string write_sweep(const test::ScratchDir& dir, const std::string& run,
                        const std::string& algorithm, double natural, double best, double kl,
                        const std::string& env = "Walker2d-v3") {
  json r;
  for (const char* a : {"natural", "critic", "random", "mad", "rs_mad"}) r[a] = attack(natural);
  r["rs"] = attack(best);
  r["rs"]["sarsa_eps"] = 0.3;
  r["rs"]["lambda"] = 10;
  r["best_attack"] = attack(best);
  r["certificate"] = {{"mean", kl}};
  const json s = {
      {"env", env}, {"algorithm", algorithm}, {"wall_seconds", 100.0}, {"results", {{"0.05", r}}}};
  std::filesystem::create_directories(dir.path() / run);
  const std::string path = dir.file(run + "/sweep.json");
  write_file_atomically(path, s.dump());
  return path;
}

test::ToolResult table(const std::string& args) {
  return test::run_tool("/usr/bin/python3 " + std::string(TOOL_PATH), args);
}

bool has_line(const std::string& out, const std::string& line) {
  return out.find("\n" + line + "\n") != std::string::npos;
}

// A DQN sweep.json: natural, random, PGD-10, PGD-50 and the certified rate at each eps given.
std::string write_dqn_sweep(
    const test::ScratchDir& dir, const std::string& run, const std::string& algorithm,
    const std::vector<std::tuple<std::string, double, double, double, double>>& at) {
  json results;
  for (const auto& [eps, natural, pgd10, pgd50, rate] : at) {
    json r;
    r["natural"] = attack(natural);
    r["random"] = attack(natural);
    r["pgd10"] = attack(pgd10);
    r["pgd50"] = attack(pgd50);
    r["best_attack"] = attack(std::min(pgd10, pgd50));
    r["certificate"] = {{"mean", rate}, {"kind", "dqn"}};
    results[eps] = r;
  }
  const json s = {{"env", "MinAtar/Freeway-v1"},
                  {"algorithm", algorithm},
                  {"wall_seconds", 50.0},
                  {"results", results}};
  std::filesystem::create_directories(dir.path() / run);
  const std::string path = dir.file(run + "/sweep.json");
  write_file_atomically(path, s.dump());
  return path;
}

// --table 3: the game's eps kept from DQN's eps sweeps, SA-DQN against DQN's medians with issue
// 15's targets.
TEST(ResultsTable, Table3KeepsTheGamesEpsAndComparesWithDqn) {
  test::ScratchDir dir("results_table3");
  std::string files;
  files += " " + write_dqn_sweep(dir, "dqn_freeway_seed0", "dqn",
                                 {{"0.05", 30, 20, 18, 0.0}, {"0.1", 30, 3, 2, 0.0}});
  files += " " + write_dqn_sweep(dir, "dqn_freeway_seed1", "dqn",
                                 {{"0.05", 34, 25, 20, 0.0}, {"0.1", 34, 5, 4, 0.02}});
  files += " " + write_dqn_sweep(dir, "sa_dqn_convex_freeway_seed0", "sa_dqn_convex",
                                 {{"0.1", 28, 28, 27, 0.95}});
  files += " " + write_dqn_sweep(dir, "sa_dqn_convex_freeway_seed1", "sa_dqn_convex",
                                 {{"0.1", 26, 25, 25, 0.85}});
  files += " " + write_dqn_sweep(dir, "sa_dqn_pgd_freeway_seed0", "sa_dqn_pgd",
                                 {{"0.1", 32, 30, 24, 0.0}});
  const test::ToolResult r = table("--table 3" + files + " --game-eps MinAtar/Freeway-v1=0.1");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(r.out.find("| 0.05 |"), std::string::npos) << "only the game's eps is kept";
  EXPECT_TRUE(
      has_line(r.out,
               "| dqn_freeway_seed0 | MinAtar/Freeway-v1 | dqn | 0.1 | 30.0 +- 1.0 | 30.0 +- "
               "1.0 | 3.0 +- 1.0 | 2.0 +- 1.0 | 2.0 | 0.000 | - / 50 s |"))
      << r.out;
  // DQN: medians natural 32, PGD-10 4 (0.12 of natural), rate 0.01. SA-DQN convex: natural 27
  // (0.84 of DQN's), PGD-50 26 (0.96 of its natural), rate 0.90.
  EXPECT_TRUE(
      has_line(r.out,
               "| dqn_freeway (2 runs) | MinAtar/Freeway-v1 | 0.1 | 32.0 | 4.0 | 3.0 | 0.010 | "
               "PGD-10 / natural 0.12 (target <= 0.2); certified rate 0.010 (target near 0) |"))
      << r.out;
  EXPECT_TRUE(
      has_line(r.out,
               "| sa_dqn_convex_freeway (2 runs) | MinAtar/Freeway-v1 | 0.1 | 27.0 | 26.5 | 26.0 | "
               "0.900 | natural / DQN's 0.84 (target >= 0.8); PGD-50 / natural 0.96 (target >= "
               "0.9); certified rate 0.900 (target >= 0.9) |"))
      << r.out;
  // One run is one run; SA-DQN (PGD) has no target of its own, only its ratios.
  EXPECT_TRUE(has_line(r.out,
                       "| sa_dqn_pgd_freeway (1 run) | MinAtar/Freeway-v1 | 0.1 | 32.0 | 30.0 | "
                       "24.0 | 0.000 | natural / DQN's 1.00; PGD-50 / natural 0.75 |"))
      << r.out;
  // A sweep of another kind is refused, naming it.
  const std::string ppo = write_sweep(dir, "ppo_walker_seed0", "ppo", 1000, 100, 10);
  const test::ToolResult bad = table("--table 3 " + ppo);
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.out.find("not a DQN sweep"), std::string::npos) << bad.out;
}

// --table 2: SA-DDPG agents against DDPG's medians, with issue 14's targets per task.
TEST(ResultsTable, Table2AgainstDdpgsMedians) {
  test::ScratchDir dir("results_table2");
  std::string files;
  files += " " + write_sweep(dir, "ddpg_hopper_seed0", "ddpg", 3000, 500, 2.0, "Hopper-v3");
  files += " " + write_sweep(dir, "ddpg_hopper_seed1", "ddpg", 3400, 700, 3.0, "Hopper-v3");
  files += " " + write_sweep(dir, "sa_ddpg_convex_hopper_seed0", "sa_ddpg_convex", 3150, 1500, 0.1,
                             "Hopper-v3");
  files += " " + write_sweep(dir, "sa_ddpg_convex_hopper_seed1", "sa_ddpg_convex", 3050, 1300, 0.3,
                             "Hopper-v3");
  const test::ToolResult r = table("--table 2" + files);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  // DDPG: medians natural 3200, best 600 (0.19 of natural), l2 2.5. SA-DDPG: 3100, 1400, 0.2.
  EXPECT_TRUE(
      has_line(r.out,
               "| ddpg_hopper (2 runs) | Hopper-v3 | 3200.00 | 600.00 | vanilla: best attack "
               "0.19 of natural (target < 0.4) | - | - |"))
      << r.out;
  EXPECT_TRUE(has_line(r.out,
                       "| sa_ddpg_convex_hopper (2 runs) | Hopper-v3 | 3100.00 | 1400.00 | natural "
                       "vs DDPG's: 0.97 (target >= 0.9) | 2.33x DDPG's (target >= 2) | 12.5x "
                       "(target >= 5) |"))
      << r.out;
  EXPECT_NE(
      r.out.find("| run | env | agent | eps | natural | critic | random | MAD | RS | RS+MAD | "
                 "best attack | l2 action certificate |"),
      std::string::npos)
      << r.out;
}

TEST(ResultsTable, RatiosAgainstPposMedianAndAgentMedians) {
  test::ScratchDir dir("results_table");
  std::string files;
  // PPO medians: natural 1500, best attack 200, KL 20.
  files += " " + write_sweep(dir, "ppo_walker_seed0", "ppo", 1000, 100, 10);
  files += " " + write_sweep(dir, "ppo_walker_seed1", "ppo", 2000, 300, 30);
  // One agent over two seeds: medians natural 1350, best 300, KL 2.5.
  files += " " + write_sweep(dir, "sa_ppo_sgld_walker_seed0", "sa_ppo_sgld", 1500, 400, 1);
  files += " " + write_sweep(dir, "sa_ppo_sgld_walker_seed1", "sa_ppo_sgld", 1200, 200, 4);
  // A variant of the same algorithm is its own agent (one run: no median row).
  files += " " + write_sweep(dir, "sa_ppo_sgld_kappa0.3_walker_seed0", "sa_ppo_sgld", 600, 900, 2);
  write_file_atomically(dir.file("walltimes.txt"), "sa_ppo_sgld_walker_seed0 321 s rc=0\n");
  const test::ToolResult r = table(files + " --walltimes " + dir.file("walltimes.txt"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_TRUE(
      has_line(r.out,
               "| sa_ppo_sgld_walker_seed0 | Walker2d-v3 | sa_ppo_sgld | 0.05 | 1500 +- 1 | "
               "1500 +- 1 | 1500 +- 1 | 1500 +- 1 | 400 +- 1 (0.3, 10) | 1500 +- 1 | 400 | "
               "1 | 321 s / 100 s |"))
      << r.out;
  EXPECT_TRUE(
      has_line(r.out, "| sa_ppo_sgld_walker_seed0 | Walker2d-v3 | 0.05 | 1.00 | 2.00 | 20 |"))
      << r.out;
  EXPECT_TRUE(
      has_line(r.out, "| sa_ppo_sgld_walker_seed1 | Walker2d-v3 | 0.05 | 0.80 | 1.00 | 5 |"))
      << r.out;
  EXPECT_TRUE(has_line(
      r.out, "| sa_ppo_sgld_walker: median of 2 runs | Walker2d-v3 | 0.05 | 0.90 | 1.50 | 8 |"))
      << r.out;
  EXPECT_TRUE(has_line(
      r.out, "| sa_ppo_sgld_kappa0.3_walker_seed0 | Walker2d-v3 | 0.05 | 0.40 | 4.50 | 10 |"))
      << r.out;
  EXPECT_EQ(r.out.find("kappa0.3_walker: median"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("ppo_walker: median"), std::string::npos) << r.out;  // PPO is the baseline
}

// A sweep of the full default suite has SA-RL's and PA-AD's results: they get columns of their
// own, "-" for a sweep without them, and the best attack names which attack it was.
TEST(ResultsTable, LearnedAttacksGetColumnsAndTheBestAttackItsName) {
  test::ScratchDir dir("results_table_learned");
  const std::string heuristic = write_sweep(dir, "ppo_walker_seed0", "ppo", 1000, 100, 10);
  const std::string path = write_sweep(dir, "wocar_ppo_walker_seed0", "wocar_ppo", 4000, 900, 1);
  json s = json::parse(std::ifstream(path));
  json& r = s["results"]["0.05"];
  r["optimal"] = attack(1200);
  r["paad"] = attack(400);
  r["best_attack"] = {{"attack", "paad"}, {"mean", 400.0}};
  write_file_atomically(path, s.dump());
  const test::ToolResult out = table(heuristic + " " + path);
  ASSERT_EQ(out.exit_code, 0) << out.out;
  EXPECT_NE(out.out.find("| RS+MAD | SA-RL | PA-AD | best attack |"), std::string::npos) << out.out;
  EXPECT_TRUE(has_line(out.out,
                       "| wocar_ppo_walker_seed0 | Walker2d-v3 | wocar_ppo | 0.05 | 4000 +- 1 | "
                       "4000 +- 1 | 4000 +- 1 | 4000 +- 1 | 900 +- 1 (0.3, 10) | 4000 +- 1 | "
                       "1200 +- 1 | 400 +- 1 | 400 (PA-AD) | 1 | - / 100 s |"))
      << out.out;
  EXPECT_TRUE(has_line(out.out,
                       "| ppo_walker_seed0 | Walker2d-v3 | ppo | 0.05 | 1000 +- 1 | 1000 +- 1 | "
                       "1000 +- 1 | 1000 +- 1 | 100 +- 1 (0.3, 10) | 1000 +- 1 | - | - | 100 | 10 | "
                       "- / 100 s |"))
      << out.out;
  // Without learned attacks in any sweep, the table keeps its columns.
  const test::ToolResult plain = table(heuristic);
  EXPECT_EQ(plain.out.find("SA-RL"), std::string::npos) << plain.out;
}

// Runs trained elsewhere and copied in (a parked checkpoint) have no walltimes.txt: the table is
// written with their training time unknown, and says so.
TEST(ResultsTable, AbsentWallTimesLeaveTheTrainingTimeUnknown) {
  test::ScratchDir dir("results_table_no_times");
  const std::string sweep = write_sweep(dir, "ppo_walker_seed0", "ppo", 1000, 100, 10);
  const test::ToolResult r = table(sweep + " --walltimes " + dir.file("absent/walltimes.txt"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("absent/walltimes.txt: no wall times recorded"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| 10 | - / 100 s |"), std::string::npos) << r.out;
}

TEST(ResultsTable, UnreadableSweepIsNamed) {
  test::ScratchDir dir("results_table_bad");
  std::filesystem::create_directories(dir.path() / "run");
  write_file_atomically(dir.file("run/sweep.json"), "{\"env\": ");
  const test::ToolResult r = table(dir.file("run/sweep.json"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("results_table: " + dir.file("run/sweep.json")), std::string::npos) << r.out;
}

}  // namespace
}  // namespace sa_rl
