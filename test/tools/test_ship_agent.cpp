// Runs scripts/ship_agent.py --resweep on a hand-made agents directory: a shipped agent's new
// full-suite sweep lands in its full_suite/ with the strongest learned attackers, replaces its
// sweep.json and table.md and updates the manifest's results but not its training fields; a sweep
// of another agent, one without a learned attack, or one whose attacker is missing is refused
// before anything is written.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "sa_rl/common/atomic_file.h"
#include "tool_runner.h"

namespace sa_rl {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

std::string read(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void write(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  write_file_atomically(path.string(), text);
}

// A trained attacker's checkpoint: the three files a learned attack is served from.
void attacker(const fs::path& dir, const std::string& tag) {
  for (const char* f : {"policy.json", "value.json", "state.json"})
    write(dir / f, json{{"tag", tag}, {"file", f}}.dump());
}

// The scratch layout: agents/ with one shipped agent and its manifest, sweep/ with a full-suite
// sweep of it whose strongest adversary and director are under sweep/eps_0.075/.
class ShipAgentResweep : public ::testing::Test {
 protected:
  ShipAgentResweep() : dir_("ship_agent") {
    agents_ = dir_.path() / "agents";
    sweep_ = dir_.path() / "sweep";
    manifest_ = {{"sa_ppo_sgld_hopper_seed2",
                  {{"env", "Hopper-v3"},
                   {"algorithm", "sa_ppo_sgld"},
                   {"command", "roslaunch sa_rl train.launch seed:=2"},
                   {"commit", "6e93e33"},
                   {"train_seconds", 307.0},
                   {"note", "trained alone."},
                   {"results",
                    {{"0.075",
                      {{"natural", 3745.0},
                       {"best_attack", {{"attack", "rs"}, {"mean", 1675.2}}},
                       {"certificate", 0.5553}}}}}}}};
    write(agents_ / "manifest.json", manifest_.dump(1));
    write(agents_ / "sa_ppo_sgld_hopper_seed2" / "state.json", json{{"iteration", 976}}.dump());
    write(agents_ / "sa_ppo_sgld_hopper_seed2" / "sweep.json", "old sweep");
    write(agents_ / "sa_ppo_sgld_hopper_seed2" / "table.md", "old table");
    attacker(sweep_ / "eps_0.075" / "adversaries" / "a" / "run", "adversary");
    attacker(sweep_ / "eps_0.075" / "directors" / "d" / "run", "director");
    sweep_json_ = {
        {"checkpoint", "/elsewhere/models/agents/sa_ppo_sgld_hopper_seed2"},
        {"policy_version", 976},
        {"episodes", 50},
        {"elapsed_seconds", 1321.4},
        {"command", "attack_sweep.py --checkpoint models/agents/sa_ppo_sgld_hopper_seed2 ..."},
        {"results",
         {{"0.075",
           {{"natural", {{"mean", 3745.0}}},
            {"optimal", {{"mean", 653.9}, {"adversary", (sweep_ / "eps_0.075/adversaries/a/run").string()}}},
            {"paad", {{"mean", 3293.0}, {"adversary", (sweep_ / "eps_0.075/directors/d/run").string()}}},
            {"best_attack", {{"attack", "optimal"}, {"mean", 653.9}}},
            {"certificate", {{"mean", 0.5553}}}}}}}};
    write(sweep_ / "table.md", "new table");
    write(sweep_ / "boxplot_eps_0.075.png", "png");
    write(sweep_ / "timings.json", "{}");
  }

  test::ToolResult resweep(const std::string& extra = "") {
    write(sweep_ / "sweep.json", sweep_json_.dump(1));
    return test::run_tool("/usr/bin/python3 " + std::string(TOOL_PATH),
                          "--resweep --name sa_ppo_sgld_hopper_seed2 --sweep " + sweep_.string() +
                              " --commit ab84d55 --agents-dir " + agents_.string() + " " + extra);
  }

  // A refused re-sweep leaves the agent and the manifest as they were.
  void expect_unchanged() {
    EXPECT_EQ(json::parse(read(agents_ / "manifest.json")), manifest_);
    EXPECT_EQ(read(agents_ / "sa_ppo_sgld_hopper_seed2" / "sweep.json"), "old sweep");
    EXPECT_FALSE(fs::exists(agents_ / "sa_ppo_sgld_hopper_seed2" / "full_suite"));
  }

  test::ScratchDir dir_;
  fs::path agents_, sweep_;
  json manifest_, sweep_json_;
};

TEST_F(ShipAgentResweep, ShipsTheSweepItsAttackersAndTheResults) {
  const test::ToolResult r = resweep("--note 'nothing heavy beside it'");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const fs::path agent = agents_ / "sa_ppo_sgld_hopper_seed2";
  EXPECT_EQ(json::parse(read(agent / "sweep.json")), sweep_json_);
  EXPECT_EQ(read(agent / "table.md"), "new table");
  EXPECT_EQ(read(agent / "full_suite" / "table.md"), "new table");
  EXPECT_EQ(read(agent / "full_suite" / "boxplot_eps_0.075.png"), "png");
  EXPECT_TRUE(fs::exists(agent / "full_suite" / "timings.json"));
  EXPECT_EQ(json::parse(read(agent / "full_suite" / "adversary" / "policy.json"))["tag"], "adversary");
  EXPECT_EQ(json::parse(read(agent / "full_suite" / "director" / "value.json"))["tag"], "director");
  const std::string command = read(agent / "full_suite" / "command.txt");
  EXPECT_NE(command.find("attack_sweep.py --checkpoint models/agents/sa_ppo_sgld_hopper_seed2"),
            std::string::npos)
      << command;
  EXPECT_NE(command.find("at ab84d55, 1321 s of sweep; nothing heavy beside it"), std::string::npos)
      << command;

  const json entry = json::parse(read(agents_ / "manifest.json"))["sa_ppo_sgld_hopper_seed2"];
  EXPECT_EQ(entry["results"]["0.075"]["best_attack"]["attack"], "optimal");
  EXPECT_DOUBLE_EQ(entry["results"]["0.075"]["best_attack"]["mean"], 653.9);
  EXPECT_EQ(entry["sweep_commit"], "ab84d55");
  EXPECT_DOUBLE_EQ(entry["sweep_elapsed_seconds"], 1321.4);
  EXPECT_EQ(entry["sweep_episodes"], 50);
  // The training fields are the shipped ones; the note keeps what it said and adds the re-sweep.
  EXPECT_EQ(entry["command"], "roslaunch sa_rl train.launch seed:=2");
  EXPECT_EQ(entry["commit"], "6e93e33");
  EXPECT_DOUBLE_EQ(entry["train_seconds"], 307.0);
  const std::string note = entry["note"];
  EXPECT_EQ(note.rfind("trained alone; re-swept with the full default suite at ab84d55 (1321 s)", 0), 0u)
      << note;
}

TEST_F(ShipAgentResweep, ASweepOfAnotherAgentIsRefused) {
  sweep_json_["checkpoint"] = "/elsewhere/models/agents/ppo_hopper_seed2";
  const test::ToolResult r = resweep();
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("not of sa_ppo_sgld_hopper_seed2"), std::string::npos) << r.out;
  expect_unchanged();
}

TEST_F(ShipAgentResweep, ASweepOfAnotherPolicyVersionIsRefused) {
  sweep_json_["policy_version"] = 488;
  const test::ToolResult r = resweep();
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("policy version 488"), std::string::npos) << r.out;
  expect_unchanged();
}

TEST_F(ShipAgentResweep, ASweepWithoutALearnedAttackIsRefused) {
  sweep_json_["results"]["0.075"].erase("paad");
  const test::ToolResult r = resweep();
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("no PA-AD attack: not a full-suite sweep"), std::string::npos) << r.out;
  expect_unchanged();
}

TEST_F(ShipAgentResweep, AMissingAttackerChangesNothing) {
  fs::remove(sweep_ / "eps_0.075" / "directors" / "d" / "run" / "value.json");
  const test::ToolResult r = resweep();
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("the strongest PA-AD attacker's checkpoint"), std::string::npos) << r.out;
  expect_unchanged();
}

TEST_F(ShipAgentResweep, AnAgentNotShippedAndTrainingFlagsAreRefused) {
  write(sweep_ / "sweep.json", sweep_json_.dump(1));
  test::ToolResult r = test::run_tool(
      "/usr/bin/python3 " + std::string(TOOL_PATH),
      "--resweep --name sa_ppo_sgld_hopper_seed9 --sweep " + sweep_.string() +
          " --commit ab84d55 --agents-dir " + agents_.string());
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("not in"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("shipped: sa_ppo_sgld_hopper_seed2"), std::string::npos) << r.out;
  r = resweep("--train-seconds 5");
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("--train-seconds: not with --resweep"), std::string::npos) << r.out;
  expect_unchanged();
}

}  // namespace
}  // namespace sa_rl
