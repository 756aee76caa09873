// Runs scripts/attack_sweep.py as a user would, on the committed pendulum checkpoint: every
// attack through evaluate.launch, a small Robust Sarsa grid, the best attack, the files it
// writes, and --resume reusing what is there.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <nlohmann/json.hpp>
#include <set>

#include "ros/child_process.h"
#include "tool_runner.h"

namespace sa_rl {
namespace {

using nlohmann::json;
using Result = sa_rl::test::ToolResult;
using sa_rl::test::ChildProcess;

const std::string kCheckpoint = sa_rl::test::fixture("ppo_pendulum");

Result sweep(const std::string& args) {
  return sa_rl::test::run_tool("/usr/bin/python3 " + std::string(TOOL_PATH), args);
}

json read_json(const std::filesystem::path& p) {
  std::ifstream in(p);
  return json::parse(in);
}

std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

class AttackSweepTest : public ::testing::Test {
 protected:
  std::string args() const {
    return "--checkpoint " + kCheckpoint +
           " --env InvertedPendulum-v2 --eps 0.1 0.3 --episodes 2 " +
           "--sarsa-eps 0.05 0.1 --sarsa-lambda 1 --rs-iterations 2 --rs-mad-alpha 0.9 "
           "--optimal-grid 0 --paad-grid 0 --out " +
           dir_.string();
  }
  sa_rl::test::ScratchDir scratch_{"sweep"};
  const std::filesystem::path& dir_ = scratch_.path();
};

TEST_F(AttackSweepTest, EveryAttackTheBestOneAndResume) {
  const Result r = sweep(args());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const json s = read_json(dir_ / "sweep.json");
  EXPECT_EQ(s["env"], "InvertedPendulum-v2");
  EXPECT_EQ(s["episodes"], 2);
  EXPECT_EQ(s["algorithm"], "ppo");
  ASSERT_EQ(s["results"].size(), 2u);
  for (const std::string eps : {"0.1", "0.3"}) {
    SCOPED_TRACE("eps " + eps);
    const json& e = s["results"][eps];
    double lowest = 1e300;
    std::string lowest_name;
    for (const std::string a : {"random", "critic", "mad", "rs", "rs_mad"}) {
      ASSERT_TRUE(e.contains(a)) << a;
      EXPECT_EQ(e[a]["returns"].size(), 2u) << a;
      if (e[a]["mean"].get<double>() < lowest) {
        lowest = e[a]["mean"];
        lowest_name = a;
      }
    }
    EXPECT_EQ(e["best_attack"]["attack"], lowest_name);
    EXPECT_DOUBLE_EQ(e["best_attack"]["mean"].get<double>(), lowest);
    // RS is the lowest over its grid; RS+MAD used that critic.
    ASSERT_EQ(e["rs_grid"].size(), 2u);
    double rs_lowest = 1e300;
    for (const json& g : e["rs_grid"]) rs_lowest = std::min(rs_lowest, g["mean"].get<double>());
    EXPECT_DOUBLE_EQ(e["rs"]["mean"].get<double>(), rs_lowest);
    EXPECT_TRUE(std::filesystem::is_regular_file(e["rs"]["critic"].get<std::string>()));
    EXPECT_EQ(e["rs_mad_grid"].size(), 1u);
    EXPECT_NEAR(e["certificate"]["eps"].get<double>(), 0.1, 1e-12)
        << "the certificate is at the first eps";
    // Every evaluation ran at its eps, from the checkpoint, for the episodes asked.
    const json random = read_json(dir_ / ("eps_" + eps) / "random" / "summary.json");
    EXPECT_NEAR(random["eps"].get<double>(), std::stod(eps), 1e-12);
    EXPECT_EQ(random["attack"], "random");
    EXPECT_LE(random["perturbation_linf"]["max"].get<double>(), std::stod(eps) + 1e-5);
    EXPECT_GT(random["perturbation_linf"]["max"].get<double>(), 0.0);
  }
  // Natural once; 3 attacks + 2 RS critics + 1 RS+MAD per eps; 2 critics trained.
  const json timings = read_json(dir_ / "timings.json");
  EXPECT_EQ(timings.size(), 1u + 2u * 6u + 2u);
  double total = 0;
  for (const auto& [key, seconds] : timings.items()) total += seconds.get<double>();
  EXPECT_NEAR(s["wall_seconds"].get<double>(), total, 1e-6);
  for (const char* f : {"table.md", "boxplot_eps_0.1.png", "boxplot_eps_0.3.png", "eps_sweep.png"})
    EXPECT_TRUE(std::filesystem::is_regular_file(dir_ / f)) << f;
  std::ifstream table(dir_ / "table.md");
  const std::string text((std::istreambuf_iterator<char>(table)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("| 0.1 |"), std::string::npos) << text;
  EXPECT_NE(text.find("| 0.3 |"), std::string::npos) << text;

  // --resume finds everything done: no critic trained, no evaluation run, the same results.
  const Result again = sweep(args() + " --resume");
  ASSERT_EQ(again.exit_code, 0) << again.out;
  EXPECT_EQ(again.out.find("attack_sweep: eps"), std::string::npos) << again.out;
  EXPECT_EQ(again.out.find("attack_sweep: critic"), std::string::npos) << again.out;
  const json s2 = read_json(dir_ / "sweep.json");
  EXPECT_EQ(s2["results"], s["results"]);
  EXPECT_EQ(read_json(dir_ / "timings.json"), timings);
  // The time the sweep took: each invocation's elapsed time, summed.
  const json invocations = read_json(dir_ / "invocations.json");
  ASSERT_EQ(invocations.size(), 2u);
  EXPECT_GT(invocations[0]["seconds"].get<double>(), 0.0);
  EXPECT_GE(s2["elapsed_seconds"].get<double>(), invocations[0]["seconds"].get<double>());
  EXPECT_EQ(invocations[1]["jobs"], s2["jobs"]);

  // --resume takes a summary only if it is this very evaluation's and a valid one: one of
  // another seed, and one without perturb_failures (written before steps carried the flag),
  // are evaluated again; the rest are kept.
  auto rewrite = [](const std::filesystem::path& path, const std::function<void(json&)>& edit) {
    json j = read_json(path);
    edit(j);
    std::ofstream(path) << j.dump(1);
  };
  rewrite(dir_ / "eps_0.1" / "random" / "summary.json", [](json& j) { j["seed"] = 99; });
  rewrite(dir_ / "eps_0.1" / "mad" / "summary.json", [](json& j) { j.erase("perturb_failures"); });
  const Result third = sweep(args() + " --resume");
  ASSERT_EQ(third.exit_code, 0) << third.out;
  EXPECT_NE(third.out.find("attack_sweep: eps 0.1 random:"), std::string::npos) << third.out;
  EXPECT_NE(third.out.find("attack_sweep: eps 0.1 mad:"), std::string::npos) << third.out;
  EXPECT_EQ(third.out.find("attack_sweep: eps 0.1 critic:"), std::string::npos) << third.out;
  EXPECT_EQ(read_json(dir_ / "eps_0.1" / "random" / "summary.json")["seed"], 0);
  EXPECT_EQ(read_json(dir_ / "eps_0.1" / "mad" / "summary.json")["perturb_failures"], 0);
}

// The optimal attack: --optimal-grid learned adversaries trained through adversary_train.launch,
// each evaluated with attack optimal, the lowest reported (the reference's rule); on the pendulum
// at one std of budget they topple the victim that random perturbations leave balancing.
// PA-AD's directors, trained by adversary_train.launch kind:=paad and served by the adversary
// node as attack paad: the lowest of its grid is the sweep's paad attack, in the table; --resume
// trains nothing again; a grid past PAAD_GRID is refused naming the flag.
TEST_F(AttackSweepTest, PaadAttackIsTheStrongestOfItsDirectors) {
  const std::string a = "--checkpoint " + kCheckpoint +
                        " --env InvertedPendulum-v2 --eps 1.0 --episodes 2 --sarsa-eps 0.1"
                        " --sarsa-lambda 1 --rs-iterations 2 --optimal-grid 0 --paad-grid 1"
                        " --learned-seeds 2 --paad-iterations 3"
                        " --out " +
                        dir_.string();
  const Result r = sweep(a);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const json e = read_json(dir_ / "sweep.json")["results"]["1"];
  // One grid point, trained with the sweep's seed and the next: two directors, two policies.
  ASSERT_EQ(e["paad_grid"].size(), 2u);
  double lowest = 1e300;
  std::set<int> seeds;
  std::set<std::string> policies;
  for (const json& g : e["paad_grid"]) {
    lowest = std::min(lowest, g["mean"].get<double>());
    const std::filesystem::path run = g["adversary"].get<std::string>();
    const json state = read_json(run / "state.json");
    EXPECT_EQ(state["iteration"], 3);
    EXPECT_EQ(state["adversary_of"]["kind"], "paad");
    seeds.insert(g["training_seed"].get<int>());
    policies.insert(read_file(run / "policy.json"));
  }
  EXPECT_EQ(seeds, (std::set<int>{0, 1}));
  EXPECT_EQ(policies.size(), 2u) << "the training seed changed nothing";
  EXPECT_EQ(e["paad_by_seed"].size(), 2u);
  EXPECT_TRUE(std::filesystem::is_regular_file(
      dir_ / "eps_1" / "directors" / "plr3e-05_vlr3e-05_ent0_clip0.4_seed1" / "run" / "state.json"));
  EXPECT_DOUBLE_EQ(e["paad"]["mean"].get<double>(), lowest);
  // On the one-action pendulum PA-AD's actor steps a full eps along the victim's sensitivity:
  // at eps 1 it topples the victim (1000 unattacked) within a few dozen steps.
  EXPECT_LT(lowest, 0.2 * e["natural"]["mean"].get<double>());
  EXPECT_LE(e["best_attack"]["mean"].get<double>(), lowest);
  const json summary =
      read_json(dir_ / "eps_1" / "paad_plr3e-05_vlr3e-05_ent0_clip0.4" / "summary.json");
  EXPECT_EQ(summary["attack"], "paad");
  EXPECT_LE(summary["perturbation_linf"]["max"].get<double>(), 1.0 + 1e-5);
  const std::string table = read_file(dir_ / "table.md");
  EXPECT_NE(table.find("PA-AD: the lowest over 2 directors (1 grid points x 2 training seeds"),
            std::string::npos)
      << table;
  EXPECT_NE(table.find("each seed's strongest: seed 0"), std::string::npos) << table;
  // Smaller than the default suite: the caption says by which flags.
  EXPECT_NE(table.find("Suite: shrunk from the full default by"), std::string::npos) << table;
  EXPECT_NE(table.find("--optimal-grid 0"), std::string::npos) << table;
  const Result again = sweep(a + " --resume");
  ASSERT_EQ(again.exit_code, 0) << again.out;
  EXPECT_EQ(again.out.find("director plr"), std::string::npos) << again.out;
  const Result bad = sweep(a + " --paad-grid 9");
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.out.find("--paad-grid 9: must be in 0..8"), std::string::npos) << bad.out;
}

TEST_F(AttackSweepTest, OptimalAttackIsTheStrongestOfItsLearnedAdversaries) {
  const std::string a = "--checkpoint " + kCheckpoint +
                        " --env InvertedPendulum-v2 --eps 1.0 --episodes 2 --sarsa-eps 0.1"
                        " --sarsa-lambda 1 --rs-iterations 2 --optimal-grid 2 --paad-grid 0"
                        " --learned-seeds 1"
                        " --optimal-iterations 20 --out " +
                        dir_.string();
  const Result r = sweep(a);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const json e = read_json(dir_ / "sweep.json")["results"]["1"];
  ASSERT_EQ(e["optimal_grid"].size(), 2u);
  double lowest = 1e300;
  for (const json& g : e["optimal_grid"]) {
    lowest = std::min(lowest, g["mean"].get<double>());
    const std::filesystem::path run = g["adversary"].get<std::string>();
    const json state = read_json(run / "state.json");
    EXPECT_EQ(state["iteration"], 20);
    EXPECT_DOUBLE_EQ(state["adversary_of"]["eps"].get<double>(), 1.0);
    EXPECT_TRUE(std::filesystem::is_regular_file(run.parent_path() / "config.yaml"));
  }
  EXPECT_DOUBLE_EQ(e["optimal"]["mean"].get<double>(), lowest);
  EXPECT_LT(lowest, 0.5 * e["natural"]["mean"].get<double>());
  EXPECT_LT(lowest, e["random"]["mean"].get<double>());
  EXPECT_LE(e["best_attack"]["mean"].get<double>(), lowest);
  const json summary =
      read_json(dir_ / "eps_1" / "optimal_plr0.001_vlr0.001_ent0_clip0.2" / "summary.json");
  EXPECT_EQ(summary["attack"], "optimal");
  EXPECT_LE(summary["perturbation_linf"]["max"].get<double>(), 1.0 + 1e-5);
  // --resume: nothing trained or evaluated again.
  const Result again = sweep(a + " --resume");
  ASSERT_EQ(again.exit_code, 0) << again.out;
  EXPECT_EQ(again.out.find("adversary plr"), std::string::npos) << again.out;
  EXPECT_EQ(again.out.find("attack_sweep: eps"), std::string::npos) << again.out;
  // A grid larger than the reference's is refused, naming the flag.
  const Result bad = sweep(a + " --optimal-grid 13");
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.out.find("--optimal-grid"), std::string::npos) << bad.out;
  // ... and so is a learned attack on a task without its settings, before any work, naming
  // what there is (SA-RL's adversary has none for MinAtar; PA-AD's director has).
  const Result q =
      sweep("--checkpoint " + sa_rl::test::fixture("dqn_breakout_checkpoint") +
            " --env MinAtar/Breakout-v1 --eps 0.1 --optimal-grid 1 --out " + (dir_ / "q").string());
  EXPECT_NE(q.exit_code, 0);
  EXPECT_NE(q.out.find("--optimal-grid: no adversary settings for MinAtar/Breakout-v1"),
            std::string::npos)
      << q.out;
  EXPECT_NE(q.out.find("there are Hopper-v3"), std::string::npos) << q.out;
  EXPECT_FALSE(std::filesystem::exists(dir_ / "q"));
}

// `./sarl run NAME.py` runs catkin's devel relay, which executes the script from another
// directory: the scripts sharing sarl_common must still find it (they did not, once).
TEST(ScriptRelays, EveryScriptRunsThroughItsDevelRelay) {
  for (const char* script : {"attack_sweep.py", "bag_report.py", "bench_capacity.py",
                             "bench_graph.py", "ship_agent.py",
                             "summary_table.py", "train_report.py"}) {
    const Result found =
        sa_rl::test::run_tool("catkin_find", std::string("--libexec sa_rl ") + script, false);
    ASSERT_EQ(found.exit_code, 0) << script << ": " << found.out;
    std::string relay = found.out.substr(0, found.out.find('\n'));
    const Result r = sa_rl::test::run_tool(relay, "--help");
    EXPECT_EQ(r.exit_code, 0) << relay << ": " << r.out;
    EXPECT_NE(r.out.find("usage:"), std::string::npos) << relay << ": " << r.out;
  }
}

// A DDPG checkpoint: the SA-DDPG reference's attacks in the ball scaled by the state std, its
// Robust Sarsa (policy evaluation of the actor) and the IBP action certificate.
TEST_F(AttackSweepTest, DdpgCheckpointGetsTheDeterministicPolicyAttacks) {
  const std::string stats = sa_rl::test::fixture("ddpg_pendulum_stats.yaml");
  const Result r = sweep("--checkpoint " + sa_rl::test::fixture("ddpg_pendulum_checkpoint") +
                         " --env InvertedPendulum-v2 --eps 0.3 --episodes 2 --sarsa-eps 0.05"
                         " --sarsa-lambda 1 --rs-sample-size 1000 --rs-updates 100"
                         " --rs-mad-alpha 0.5 --optimal-grid 0 --paad-grid 0 --state-stats " +
                         stats + " --out " + dir_.string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const json s = read_json(dir_ / "sweep.json");
  EXPECT_EQ(s["algorithm"], "ddpg");
  const json& e = s["results"]["0.3"];
  EXPECT_EQ(e["certificate"]["kind"], "action");
  EXPECT_EQ(e["certificate"]["method"], "ibp");
  EXPECT_GT(e["certificate"]["l2"].get<double>(), 0.0);
  EXPECT_LE(e["certificate"]["linf"].get<double>(), e["certificate"]["l2"].get<double>() + 1e-9);
  // The largest state std of the stats file (0.467894): no attack moves a state further than
  // eps times it, and the random attack uses the ball.
  for (const std::string a : {"random", "critic", "mad"}) {
    const json summary = read_json(dir_ / "eps_0.3" / a / "summary.json");
    EXPECT_TRUE(summary["eps_scaled"].get<bool>()) << a;
    EXPECT_LE(summary["perturbation_linf"]["max"].get<double>(), 0.3 * 0.467894 + 1e-5) << a;
    EXPECT_EQ(summary["perturb_failures"], 0) << a;
  }
  EXPECT_GT(read_json(dir_ / "eps_0.3" / "random" / "summary.json")["perturbation_linf"]["max"]
                .get<double>(),
            0.1);
  const json critic = read_json(e["rs"]["critic"].get<std::string>() + ".report.json");
  EXPECT_EQ(critic["policy"], "deterministic");
  EXPECT_EQ(critic["updates"], 100);
}

// --paad-grid on a DQN checkpoint: PA-AD's Atari director trained through the graph
// (adversary_train.launch kind:=paad on the Q victim) and evaluated by attack paad, its grid in
// sweep.json and its column in the table, in the best attack.
TEST_F(AttackSweepTest, DqnCheckpointTakesPaadsAtariDirectorOnRequest) {
  const Result r = sweep("--checkpoint " + sa_rl::test::fixture("dqn_breakout_checkpoint") +
                         " --env MinAtar/Breakout-v1 --eps 0.2 --episodes 2 --paad-grid 1"
                         " --learned-seeds 1 --paad-iterations 2 --out " + dir_.string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const json s = read_json(dir_ / "sweep.json");
  const json& e = s["results"]["0.2"];
  ASSERT_TRUE(e.contains("paad")) << e.dump();
  ASSERT_EQ(e["paad_grid"].size(), 1u);
  EXPECT_EQ(e["paad_grid"][0]["training_seed"], 0);
  EXPECT_EQ(e["paad"]["returns"].size(), 2u);
  EXPECT_LE(e["best_attack"]["mean"].get<double>(), e["paad"]["mean"].get<double>());
  const std::string director = e["paad_grid"][0]["adversary"].get<std::string>();
  const json state = read_json(std::filesystem::path(director) / "state.json");
  EXPECT_EQ(state["iteration"], 2);
  EXPECT_EQ(state["adversary_of"]["kind"], "paad");
  // Two of Breakout's three actions: the direction's last entry is minus their sum.
  const json policy = read_json(std::filesystem::path(director) / "policy.json");
  EXPECT_EQ(policy["layers"].back()["out"], 2);
  const json summary =
      read_json(dir_ / "eps_0.2" / "paad_plr3e-05_vlr3e-05_ent0_clip0.4" / "summary.json");
  EXPECT_EQ(summary["attack"], "paad");
  EXPECT_EQ(summary["perturb_failures"], 0);
  EXPECT_LE(summary["perturbation_linf"]["max"].get<double>(), 0.2 + 1e-6);
  std::ifstream table(dir_ / "table.md");
  const std::string text((std::istreambuf_iterator<char>(table)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("| eps | natural | random | PGD-10 | PGD-50 | PA-AD | best attack |"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("PA-AD: the lowest over 1 directors"), std::string::npos) << text;
}

// A DQN checkpoint gets Table 3's evaluation: natural, random, PGD-10, PGD-50 and the certified
// action rate per eps, and the eps rule (the smallest eps whose PGD-10 reward is <= 20% of the
// natural one). The committed agent (train_dqn.test's) scores 2-5 and PGD at eps 0.2 takes it to 0.
TEST_F(AttackSweepTest, DqnCheckpointGetsPgdAndTheCertifiedRate) {
  const Result r =
      sweep("--checkpoint " + sa_rl::test::fixture("dqn_breakout_checkpoint") +
            " --env MinAtar/Breakout-v1 --eps 0.001 0.2 --episodes 3 --out " + dir_.string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const json s = read_json(dir_ / "sweep.json");
  EXPECT_EQ(s["algorithm"], "dqn");
  for (const std::string eps : {"0.001", "0.2"}) {
    SCOPED_TRACE("eps " + eps);
    const json& e = s["results"][eps];
    for (const std::string a : {"natural", "random", "pgd10", "pgd50"}) {
      ASSERT_TRUE(e.contains(a)) << a;
      EXPECT_EQ(e[a]["returns"].size(), 3u) << a;
    }
    ASSERT_TRUE(e["certificate"].is_object())
        << "no certificate: " << e.value("certificate_error", std::string("(no reason)"));
    EXPECT_EQ(e["certificate"]["kind"], "dqn");
    EXPECT_EQ(e["certificate"]["method"], "ibp");
    EXPECT_DOUBLE_EQ(e["certificate"]["eps"].get<double>(), std::stod(eps));
    const json pgd50 = read_json(dir_ / ("eps_" + eps) / "pgd50" / "summary.json");
    EXPECT_NE(pgd50["command"].get<std::string>().find("attack_steps:=50"), std::string::npos);
    EXPECT_LE(pgd50["perturbation_linf"]["max"].get<double>(), std::stod(eps) + 1e-6);
  }
  // A tiny box certifies more states than a large one.
  EXPECT_GE(s["results"]["0.001"]["certificate"]["rate"].get<double>(),
            s["results"]["0.2"]["certificate"]["rate"].get<double>());
  EXPECT_GT(s["results"]["0.001"]["natural"]["mean"].get<double>(), 0.0);
  EXPECT_EQ(s["results"]["0.2"]["pgd10"]["mean"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(s["eps_pgd10_loses_80_percent"].get<double>(),
                   s["results"]["0.001"]["pgd10"]["mean"].get<double>() <=
                           0.2 * s["results"]["0.001"]["natural"]["mean"].get<double>()
                       ? 0.001
                       : 0.2);
  std::ifstream table(dir_ / "table.md");
  const std::string text((std::istreambuf_iterator<char>(table)), std::istreambuf_iterator<char>());
  EXPECT_NE(
      text.find(
          "| eps | natural | random | PGD-10 | PGD-50 | best attack | certified action rate |"),
      std::string::npos);
  EXPECT_NE(text.find("Smallest eps at which PGD-10 costs >= 80% of the natural reward"),
            std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(dir_ / "eps_sweep.png"));
}

// Without the paths (each sweep writes its critics under its own --out).
json without_paths(json j) {
  if (j.is_object()) {
    j.erase("critic");
    for (auto& [key, value] : j.items()) value = without_paths(value);
  } else if (j.is_array()) {
    for (auto& value : j) value = without_paths(value);
  }
  return j;
}

// Where two JSON documents first differ, as a path ("" if they are equal): a failure names it
// instead of printing both documents whole.
std::string first_difference(const json& a, const json& b, const std::string& at = "") {
  if (a.type() != b.type()) return at + " (types differ)";
  if (a.is_object()) {
    for (const auto& [key, value] : a.items()) {
      if (!b.contains(key)) return at + "/" + key + " (missing on the right)";
      const std::string d = first_difference(value, b[key], at + "/" + key);
      if (!d.empty()) return d;
    }
    for (const auto& [key, value] : b.items())
      if (!a.contains(key)) return at + "/" + key + " (missing on the left)";
    return "";
  }
  if (a.is_array()) {
    if (a.size() != b.size())
      return at + " (sizes " + std::to_string(a.size()) + ", " + std::to_string(b.size()) + ")";
    for (size_t i = 0; i < a.size(); ++i) {
      const std::string d = first_difference(a[i], b[i], at + "/" + std::to_string(i));
      if (!d.empty()) return d;
    }
    return "";
  }
  return a == b ? "" : at + ": " + a.dump() + " vs " + b.dump();
}

// Critics and evaluations running side by side (each graph on a master of its own) give what
// one at a time gives: every step is seeded by itself, and graphs do not meet. The one at a time
// also calls its adversaries directly in a manager (--in-process), the other over TCP: the
// perturbations are the same either way.
TEST_F(AttackSweepTest, StepsSideBySideGiveTheResultsOfOneAtATime) {
  const std::string common = "--checkpoint " + sa_rl::test::fixture("ddpg_pendulum_checkpoint") +
                             " --env InvertedPendulum-v2 --eps 0.3 --episodes 3 --envs 2"
                             " --sarsa-eps 0.05 0.2 --sarsa-lambda 1 --rs-sample-size 1000"
                             " --rs-updates 100 --rs-mad-alpha 0.5 0.9 --optimal-grid 0"
                             " --paad-grid 0 --state-stats " +
                             sa_rl::test::fixture("ddpg_pendulum_stats.yaml");
  const Result one = sweep(common + " --jobs 1 --in-process --out " + (dir_ / "one").string());
  ASSERT_EQ(one.exit_code, 0) << one.out;
  const Result three = sweep(common + " --jobs 3 --out " + (dir_ / "three").string());
  ASSERT_EQ(three.exit_code, 0) << three.out;
  const json a = read_json(dir_ / "one" / "sweep.json");
  const json b = read_json(dir_ / "three" / "sweep.json");
  EXPECT_EQ(a["jobs"], 1);
  EXPECT_EQ(b["jobs"], 3);
  EXPECT_EQ(first_difference(without_paths(a["results"]), without_paths(b["results"])), "");
  EXPECT_EQ(read_json(dir_ / "three" / "eps_0.3" / "mad" / "summary.json")["env_copies"], 2);
  const auto command = [&](const char* run) {
    return read_json(dir_ / run / "eps_0.3" / "mad" / "summary.json")["command"].get<std::string>();
  };
  EXPECT_NE(command("one").find("in_process:=true"), std::string::npos) << command("one");
  EXPECT_NE(command("three").find("in_process:=false"), std::string::npos) << command("three");
  // Each step is timed once: 2 critics, natural, random, critic, MAD, 2 RS, 2 RS+MAD.
  EXPECT_EQ(read_json(dir_ / "three" / "timings.json").size(), 10u);
}

// A step that fails ends the sweep with its reason, stops the steps beside it and writes no
// sweep.json.
TEST_F(AttackSweepTest, AFailedStepStopsTheSweep) {
  const Result r = sweep(args() + " --jobs 3 --timeout 0.5");
  EXPECT_NE(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("did not finish within 0.5 s (--timeout)"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir_ / "sweep.json"));
  // Nothing of it is left running (every step's command names the output directory; "[/]..."
  // so that the pattern does not match the shell running pgrep).
  const Result left = sa_rl::test::run_tool("pgrep -af", "'[/]" + dir_.string().substr(1) + "'");
  EXPECT_NE(left.exit_code, 0) << "still running:\n" << left.out;
}

// A private master that does not come up ends the sweep with its reason, not a traceback.
TEST_F(AttackSweepTest, AMasterThatDoesNotComeUpEndsTheSweepSayingSo) {
  sa_rl::test::ScratchDir bin("sweep_bin");
  std::filesystem::create_directories(bin.path());
  std::ofstream(bin.file("rosmaster")) << "#!/bin/bash\nexit 3\n";
  std::filesystem::permissions(bin.file("rosmaster"), std::filesystem::perms::owner_all);
  const Result r = sa_rl::test::run_tool(
      "PATH=" + bin.path().string() + ":$PATH /usr/bin/python3 " + std::string(TOOL_PATH), args());
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_NE(r.out.find("attack_sweep: rosmaster for http://localhost:"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("exited with code 3 before answering"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("Traceback"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir_ / "sweep.json"));
}

// The processes that carry `mark` in their environment: the sweep, its steps and every node
// their roslaunch started (roslaunch puts each node in a session of its own and names neither the
// sweep nor its directory on the node's command line, but passes the environment on).
std::vector<pid_t> processes_marked(const std::string& mark) {
  std::vector<pid_t> found;
  for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
    const std::string name = entry.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream environ(entry.path() / "environ", std::ios::binary);
    const std::string text((std::istreambuf_iterator<char>(environ)), std::istreambuf_iterator<char>());
    if (('\0' + text).find('\0' + mark + '\0') != std::string::npos)
      found.push_back(static_cast<pid_t>(std::stol(name)));
  }
  return found;
}

std::string command_lines(const std::vector<pid_t>& pids) {
  std::string text;
  for (const pid_t pid : pids) {
    std::ifstream cmdline("/proc/" + std::to_string(pid) + "/cmdline", std::ios::binary);
    std::string args((std::istreambuf_iterator<char>(cmdline)), std::istreambuf_iterator<char>());
    std::replace(args.begin(), args.end(), '\0', ' ');
    text += "\n  " + std::to_string(pid) + ": " + args.substr(0, 160);
  }
  return text;
}

// Within `seconds`, no process carries `mark` any more (the sweep's, its steps', their nodes').
void expect_nothing_left(const std::string& mark, int seconds) {
  const auto gone = std::chrono::steady_clock::now() + std::chrono::seconds(seconds);
  while (!processes_marked(mark).empty() && std::chrono::steady_clock::now() < gone)
    ::usleep(200000);
  EXPECT_EQ(processes_marked(mark), std::vector<pid_t>{})
      << "left running after SIGTERM:" << command_lines(processes_marked(mark));
}

// SIGTERM (what a reproduce script or a job scheduler sends) stops the sweep and every step it
// started: each runs in a process group of its own, which a signal to the sweep alone does not
// reach. Nothing of it is left running (no node either), it exits 143 saying so, and no
// sweep.json is written. The sweep starts with SIGINT ignored, as a background job of a
// non-interactive shell (a reproduce script) does: a step that inherited that would ignore the
// SIGINT that stops it, and the deadline's SIGKILL would then orphan the nodes of the graphs.
TEST_F(AttackSweepTest, SigtermStopsTheSweepAndEveryStepUnderWay) {
  const std::string mark = "SA_RL_SWEEP_UNDER_TEST=" + dir_.string();
  ChildProcess sweep_process(
      {"/bin/sh", "-c",
       "trap '' INT; exec env " + mark + " /usr/bin/python3 " + TOOL_PATH + " --checkpoint " +
           kCheckpoint +
           " --env InvertedPendulum-v2 --eps 0.1 --episodes 20000 --sarsa-eps 0.05 0.1"
           " --sarsa-lambda 1 --rs-iterations 100000 --optimal-grid 0 --paad-grid 0 --jobs 2"
           " --out " + dir_.string()},
      "sweep_sigterm");
  // Until its steps run: the critics' training, and the natural evaluation's graph up and
  // through its first episode (a roslaunch stopped while it starts nodes is the next test's).
  const std::filesystem::path evaluation_log = dir_ / "eps_0.1" / "natural" / "evaluate.log";
  const auto first_episode = [&] {
    std::ifstream in(evaluation_log);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    return text.find("episode 1 finished") != std::string::npos;
  };
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(90);
  while (!first_episode() && std::chrono::steady_clock::now() < deadline) ::usleep(200000);
  ASSERT_TRUE(first_episode()) << command_lines(processes_marked(mark)) << "\n"
                               << sweep_process.output();
  // The sweep, its two masters, rs_train, roslaunch and the graph's three nodes.
  ASSERT_GE(processes_marked(mark).size(), 8u) << command_lines(processes_marked(mark));
  sweep_process.kill(SIGTERM);
  EXPECT_EQ(sweep_process.wait(60), 143) << sweep_process.output();
  // Each step stopped on its SIGINT, none by the SIGKILL that follows when one does not.
  EXPECT_EQ(sweep_process.output().find("killed"), std::string::npos) << sweep_process.output();
  expect_nothing_left(mark, 30);
  EXPECT_FALSE(std::filesystem::exists(dir_ / "sweep.json"));
}

// SIGTERM while the evaluation's roslaunch is still starting its nodes: roslaunch may then not
// stop on its SIGINT (it was seen to hang), and what it started lives in sessions of its own.
// The sweep still exits 143 and leaves nothing running: after 20 s it kills the step's group and
// every process that carries the step's environment.
TEST_F(AttackSweepTest, SigtermWhileAGraphStartsLeavesNothingRunning) {
  const std::string mark = "SA_RL_SWEEP_UNDER_TEST=" + dir_.string();
  ChildProcess sweep_process(
      {"/usr/bin/env", mark, "/usr/bin/python3", TOOL_PATH, "--checkpoint", kCheckpoint, "--env",
       "InvertedPendulum-v2", "--eps", "0.1", "--episodes", "20000", "--sarsa-eps", "0.05",
       "--sarsa-lambda", "1", "--rs-iterations", "100000", "--optimal-grid", "0", "--paad-grid",
       "0", "--jobs", "2", "--out", dir_.string()},
      "sweep_sigterm_starting");
  const auto roslaunch_started = [&] {
    for (const pid_t pid : processes_marked(mark))
      if (command_lines({pid}).find("roslaunch sa_rl evaluate.launch") != std::string::npos)
        return true;
    return false;
  };
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!roslaunch_started() && std::chrono::steady_clock::now() < deadline) ::usleep(20000);
  ASSERT_TRUE(roslaunch_started()) << sweep_process.output();
  ::usleep(300000);  // into the launch of its nodes
  sweep_process.kill(SIGTERM);
  EXPECT_EQ(sweep_process.wait(60), 143) << sweep_process.output();
  expect_nothing_left(mark, 10);
  EXPECT_FALSE(std::filesystem::exists(dir_ / "sweep.json"));
}

TEST_F(AttackSweepTest, BadInputIsRefusedBeforeAnyWork) {
  const std::string base = "--checkpoint " + kCheckpoint + " --out " + dir_.string();
  const struct {
    std::string args, message;
  } cases[] = {
      {"--env InvertedPendulum-v2 --eps -0.1", "--eps -0.1: every value must be > 0"},
      {"--env Hopper-v3 --eps 0.1", "trained on InvertedPendulum-v2"},
      {"--env InvertedPendulum-v2 --eps 0.1 --sarsa-lambda -1", "--sarsa-lambda -1"},
      {"--env InvertedPendulum-v2 --eps 0.1 --rs-mad-alpha 2", "--rs-mad-alpha 2"},
      {"--env InvertedPendulum-v2 --eps 0.1 --episodes 0", "--episodes 0"},
      {"--env InvertedPendulum-v2 --eps 0.1 --jobs 0", "--jobs 0 / --envs 10: must be >= 1"},
      {"--env InvertedPendulum-v2 --eps 0.1 --envs 0", "--envs 0: must be >= 1"},
      {"--env InvertedPendulum-v2 --eps 0.1 --learned-seeds 0", "--learned-seeds 0: must be >= 1"},
  };
  for (const auto& c : cases) {
    const Result r = sweep(base + " " + c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.out;
    EXPECT_NE(r.out.find(c.message), std::string::npos) << c.args << "\n" << r.out;
    EXPECT_FALSE(std::filesystem::exists(dir_)) << c.args << ": wrote before checking";
  }
  const Result missing =
      sweep("--checkpoint /nonexistent --env InvertedPendulum-v2 --eps 0.1 --out " + dir_.string());
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.out.find("not a checkpoint directory"), std::string::npos) << missing.out;
}

}  // namespace
}  // namespace sa_rl
