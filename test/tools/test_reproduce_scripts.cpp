// scripts/reproduce_table{1,2,3}.sh refuse bad arguments before any work: exit 2, a message
// naming the option and what it allows, and nothing written (OUT is not even created).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>
#include <vector>

#include "sa_rl/common/atomic_file.h"
#include "tool_runner.h"

namespace sa_rl {
namespace {

struct BadCall {
  const char* script;
  const char* args;
  const char* message;  // the whole line on stderr
};

const BadCall kBadCalls[] = {
    {"reproduce_table1", "--bogus 1",
     "reproduce_table1: unknown option --bogus (options: --envs, --agents, --seeds, --jobs, "
     "--iterations, --actors, --out, --sweep-args, --train-only)"},
    {"reproduce_table1", "--train-only yes", "reproduce_table1: --train-only: yes is not 0 or 1"},
    {"reproduce_table1", "--seeds", "reproduce_table1: --seeds needs a value"},
    {"reproduce_table1", "--seeds '0 x'", "reproduce_table1: --seeds: x is not an integer >= 0"},
    {"reproduce_table1", "--jobs 0", "reproduce_table1: --jobs: 0 is not an integer >= 1"},
    {"reproduce_table1", "--actors two", "reproduce_table1: --actors: two is not an integer >= 1"},
    {"reproduce_table1", "--iterations -3",
     "reproduce_table1: --iterations: -3 is not an integer >= 1"},
    {"reproduce_table1", "--envs Ant-v3",
     "reproduce_table1: --envs: Ant-v3 has no attack budget here (Hopper-v3, Walker2d-v3, "
     "Humanoid-v3, InvertedPendulum-v2)"},
    {"reproduce_table1", "--agents adv_ppo_critic_r1.5",
     "reproduce_table1: --agents adv_ppo_critic_r1.5: the attack ratio 1.5 is not a number in "
     "(0, 1]"},
    {"reproduce_table2", "--agents td3",
     "reproduce_table2: --agents: td3 is not one of ddpg, sa_ddpg_sgld, sa_ddpg_convex"},
    {"reproduce_table2", "--envs Humanoid-v3",
     "reproduce_table2: --envs: Humanoid-v3 has no DDPG config (Ant-v3, Hopper-v3, "
     "InvertedPendulum-v2, Reacher-v2, Walker2d-v3)"},
    {"reproduce_table2", "--scale Hopper-v3=2",
     "reproduce_table2: --scale: Hopper-v3=2: expected ENV=F with 0 < F <= 1"},
    {"reproduce_table2", "--seeds -1", "reproduce_table2: --seeds: -1 is not an integer >= 0"},
    {"reproduce_table2", "--jobs 1.5", "reproduce_table2: --jobs: 1.5 is not an integer >= 1"},
    {"reproduce_table3", "--games Pong",
     "reproduce_table3: --games: Pong has no DQN config (Asterix, Breakout, Freeway, Seaquest, "
     "SpaceInvaders)"},
    {"reproduce_table3", "--agents rainbow",
     "reproduce_table3: --agents: rainbow is not one of dqn, sa_dqn_convex, sa_dqn_pgd, adv_dqn"},
    {"reproduce_table3", "--scale 0", "reproduce_table3: --scale: 0: expected 0 < F <= 1"},
    {"reproduce_table3", "--scale 0.00", "reproduce_table3: --scale: 0.00: expected 0 < F <= 1"},
    {"reproduce_table2", "--scale Reacher-v2=.0",
     "reproduce_table2: --scale: Reacher-v2=.0: expected ENV=F with 0 < F <= 1"},
    {"reproduce_table3", "--eps-grid '0.1 1.5'",
     "reproduce_table3: --eps-grid: 1.5: expected numbers in (0, 1]"},
    {"reproduce_table3", "--episodes 0", "reproduce_table3: --episodes: 0 is not an integer >= 1"},
    {"reproduce_table3", "--seeds 'a'", "reproduce_table3: --seeds: a is not an integer >= 0"},
    {"reproduce_table3", "--dqn-from /nonexistent/agents",
     "reproduce_table3: --dqn-from: /nonexistent/agents is not a directory"},
    {"reproduce_table3", "--kappa 0",
     "reproduce_table3: --kappa: 0: expected a decimal number > 0 (e.g. 0.05)"},
    {"reproduce_table3", "--kappa 0.000",
     "reproduce_table3: --kappa: 0.000: expected a decimal number > 0 (e.g. 0.05)"},
    {"reproduce_table3", "--kappa -0.05",
     "reproduce_table3: --kappa: -0.05: expected a decimal number > 0 (e.g. 0.05)"},
    {"reproduce_table3", "--kappa 5e-2",
     "reproduce_table3: --kappa: 5e-2: expected a decimal number > 0 (e.g. 0.05)"},
    {"reproduce_table3", "--pgd-hinge mean",
     "reproduce_table3: --pgd-hinge: mean: expected batch_sum or per_sample"},
    {"reproduce_table3", "--game-eps Freeway",
     "reproduce_table3: --game-eps: Freeway: expected GAME=EPS with GAME one of --games (Breakout "
     "Freeway SpaceInvaders) and 0 < EPS < 0.5"},
    {"reproduce_table3", "--game-eps 'Breakout=0.05 Freeway=0.5'",
     "reproduce_table3: --game-eps: Freeway=0.5: expected GAME=EPS with GAME one of --games "
     "(Breakout Freeway SpaceInvaders) and 0 < EPS < 0.5"},
    {"reproduce_table3", "--games Breakout --game-eps Freeway=0.4",
     "reproduce_table3: --game-eps: Freeway=0.4: expected GAME=EPS with GAME one of --games "
     "(Breakout) and 0 < EPS < 0.5"},
};

TEST(ReproduceScripts, RefuseBadArgumentsNamingTheOptionBeforeAnyWork) {
  for (const BadCall& c : kBadCalls) {
    SCOPED_TRACE(std::string(c.script) + " " + c.args);
    test::ScratchDir dir(std::string("reproduce_") + c.script);
    const std::string script = std::string(SA_RL_SOURCE_DIR) + "/scripts/" + c.script + ".sh";
    // --out first so that a bad value later on the line is what is refused; a script that
    // accepted it would start work: the timeout stops it (and the test fails on OUT).
    const test::ToolResult r = test::run_tool("timeout -s INT -k 5 30 bash " + script,
                                              "--out " + dir.file("out") + " " + c.args);
    EXPECT_EQ(r.exit_code, 2) << r.out;
    EXPECT_EQ(r.out, std::string(c.message) + "\n");
    EXPECT_FALSE(std::filesystem::exists(dir.path())) << "the script wrote before refusing";
  }
}

// --dqn-from: an agent without its sweep is refused, naming the file, before anything is written.
TEST(ReproduceScripts, DqnFromRefusesAnAgentWithoutItsSweep) {
  test::ScratchDir dir("reproduce_dqn_from_missing");
  const std::filesystem::path agent = dir.path() / "agents/dqn_breakout_seed0";
  std::filesystem::create_directories(agent);
  std::ofstream(agent / "policy.json") << "{}";
  std::ofstream(agent / "state.json") << "{}";
  const std::string script = std::string(SA_RL_SOURCE_DIR) + "/scripts/reproduce_table3.sh";
  const test::ToolResult r = test::run_tool(
      "timeout -s INT -k 5 30 bash " + script,
      "--games Breakout --seeds 0 --out " + dir.file("out") + " --dqn-from " + dir.file("agents"));
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_EQ(r.out, "reproduce_table3: --dqn-from: " + agent.string() +
                       "/sweep.json is missing (a shipped DQN agent has policy.json, state.json "
                       "and sweep.json)\n");
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "out"));
}

// --dqn-from with the shipped agents: no training, the models and sweeps are the shipped ones and
// the game's eps comes from their sweeps (Breakout's two seeds pick 0.02 and 0.05).
TEST(ReproduceScripts, DqnFromTakesTheShippedAgentsModelsAndSweeps) {
  test::ScratchDir dir("reproduce_dqn_from");
  const std::string agents = std::string(SA_RL_SOURCE_DIR) + "/models/agents";
  const std::string script = std::string(SA_RL_SOURCE_DIR) + "/scripts/reproduce_table3.sh";
  // No roslaunch on PATH: a training would fail the call.
  const test::ToolResult r =
      test::run_tool("PATH=/usr/bin:/bin timeout -s INT -k 5 60 bash " + script,
                     "--games Breakout --seeds '0 1' --dqn-only --out " + dir.file("out") +
                         " --dqn-from " + agents);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  for (const char* seed : {"0", "1"}) {
    const std::string name = std::string("dqn_breakout_seed") + seed;
    SCOPED_TRACE(name);
    EXPECT_EQ(read_file(dir.file("out/runs/" + name + "/best/policy.json")),
              read_file(agents + "/" + name + "/policy.json"));
    EXPECT_EQ(read_file(dir.file("out/runs/" + name + "/best/state.json")),
              read_file(agents + "/" + name + "/state.json"));
    EXPECT_EQ(read_file(dir.file("out/sweeps/" + name + "/sweep.json")),
              read_file(agents + "/" + name + "/sweep.json"));
    EXPECT_NE(
        read_file(dir.file("out/commands.txt")).find("# " + name + ": the DQN agent of " + agents),
        std::string::npos);
  }
  const std::string eps = read_file(dir.file("out/eps/Breakout.txt"));
  EXPECT_EQ(eps.substr(0, eps.find('\n')), "0.05") << eps;
  // Nothing trained; the wall times are the shipped trainings', from the manifest, once each
  // however often the agents are imported.
  const test::ToolResult again = test::run_tool(
      "PATH=/usr/bin:/bin timeout -s INT -k 5 60 bash " + script,
      "--games Breakout --seeds 0 --dqn-only --out " + dir.file("out") + " --dqn-from " + agents);
  ASSERT_EQ(again.exit_code, 0) << again.out;
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "out/runs/dqn_breakout_seed0.log"));
  const nlohmann::json manifest = nlohmann::json::parse(read_file(agents + "/manifest.json"));
  std::string expected;
  for (const char* seed : {"0", "1"}) {
    const nlohmann::json& a = manifest.at(std::string("dqn_breakout_seed") + seed);
    expected += std::string("dqn_breakout_seed") + seed + " " +
                std::to_string(std::lround(a.at("train_seconds").get<double>())) +
                " s rc=0 (the shipped agent's, trained at " + a.at("commit").get<std::string>() +
                ")\n";
  }
  EXPECT_EQ(read_file(dir.file("out/runs/walltimes.txt")), expected);
}

// A bash script at PATH (a stand-in roslaunch) running BODY.
void write_executable(const std::string& path, const std::string& body) {
  {
    std::ofstream f(path);
    f << "#!/bin/bash\n" << body;
  }
  std::filesystem::permissions(path, std::filesystem::perms::owner_all);
}

// A stand-in roslaunch at PATH: runs FIRST_LINES, then writes its run's state.json (out_dir:=)
// with every step done, as a training that finished.
void write_finishing_roslaunch(const std::string& path, const std::string& first_lines) {
  write_executable(
      path,
      first_lines +
          "\nfor a in \"$@\"; do case \"$a\" in out_dir:=*) d=\"${a#out_dir:=}\";; esac; done\n"
          "mkdir -p \"$d\" && echo '{\"env_steps\": 1000000000}' > \"$d/state.json\"\n");
}

// The reproduce_table2.sh call the fault tests make, with the stand-ins of DIR/bin first on PATH:
// one short training (DDPG InvertedPendulum seed 0) into OUT.
std::string table2_pendulum_call(const test::ScratchDir& dir, const std::string& out) {
  return "PATH=" + dir.file("bin") + ":$PATH setsid bash " + std::string(SA_RL_SOURCE_DIR) +
         "/scripts/reproduce_table2.sh --envs InvertedPendulum-v2 --agents ddpg --seeds 0 "
         "--train-only --out " +
         out;
}

// reproduce_table3.sh with a stand-in roslaunch that records its arguments (in
// DIR/roslaunch.args) and finishes the run without a selected model, which ends the script
// before any sweep; the shipped DQN agents give the game's eps.
test::ToolResult table3_stand_in(const test::ScratchDir& dir, const std::string& args) {
  std::filesystem::create_directories(dir.path() / "bin");
  write_finishing_roslaunch(dir.file("bin/roslaunch"),
                            "echo \"$@\" >> " + dir.file("roslaunch.args"));
  const std::string script = std::string(SA_RL_SOURCE_DIR) + "/scripts/reproduce_table3.sh";
  return test::run_tool(
      "PATH=" + dir.file("bin") + ":/usr/bin:/bin timeout -s INT -k 5 60 bash " + script,
      args + " --scale 0.2 --out " + dir.file("out") + " --dqn-from " +
          std::string(SA_RL_SOURCE_DIR) + "/models/agents");
}

// --kappa: the SA-DQN agents train with it and are named by it (runs, configs), apart from the
// reference's kappa.
TEST(ReproduceScripts, KappaWeighsTheRegularizerAndNamesTheAgent) {
  test::ScratchDir dir("reproduce_kappa");
  const test::ToolResult r =
      table3_stand_in(dir, "--games Breakout --seeds 0 --agents sa_dqn_convex --kappa 0.05");
  EXPECT_NE(r.exit_code, 0) << r.out;
  const std::string run = dir.file("out/runs/sa_dqn_convex_kappa0.05_breakout_seed0");
  EXPECT_NE(r.out.find("reproduce_table3: sa_dqn_convex_kappa0.05_breakout_seed0 has no selected "
                       "model (" +
                       run + "/best)"),
            std::string::npos)
      << r.out;
  const std::string config =
      dir.file("out/configs/sa_dqn_convex_kappa0.05/MinAtar_Breakout-v1.yaml");
  const std::string launched = read_file(dir.file("roslaunch.args"));
  EXPECT_NE(launched.find("algo:=sa_dqn solver:=convex config:=" + config), std::string::npos)
      << launched;
  EXPECT_NE(launched.find("out_dir:=" + run + " "), std::string::npos) << launched;
  const std::string yaml = read_file(config);
  EXPECT_NE(yaml.find("\nkappa: 0.05\n"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("\nregularizer: convex\n"), std::string::npos) << yaml;
  EXPECT_EQ(yaml.find("pgd_hinge"), std::string::npos) << yaml;
  // The game's eps over both shipped DQN seeds (0.02 and 0.05), though only seed 0 trains.
  EXPECT_NE(yaml.find("\nrobust_eps: 0.05\n"), std::string::npos) << yaml;
  EXPECT_TRUE(std::filesystem::exists(dir.path() / "out/sweeps/dqn_breakout_seed1/sweep.json"));
  EXPECT_NE(yaml.find("\ntotal_steps: 1000000\n"), std::string::npos) << yaml;
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "out/configs/sa_dqn_convex"))
      << "the reference's kappa keeps its own name";
}

// --pgd-hinge per_sample: SA-DQN (PGD) trains with the paper's hinge and is named by it.
TEST(ReproduceScripts, PerSampleHingeGoesToThePgdAgentsConfigAndName) {
  test::ScratchDir dir("reproduce_hinge");
  const test::ToolResult r = table3_stand_in(
      dir, "--games Breakout --seeds 0 --agents sa_dqn_pgd --kappa 0.05 --pgd-hinge per_sample");
  EXPECT_NE(r.exit_code, 0) << r.out;
  const std::string name = "sa_dqn_pgd_per_sample_kappa0.05";
  EXPECT_NE(r.out.find("reproduce_table3: " + name + "_breakout_seed0 has no selected model"),
            std::string::npos)
      << r.out;
  const std::string config = dir.file("out/configs/" + name + "/MinAtar_Breakout-v1.yaml");
  const std::string launched = read_file(dir.file("roslaunch.args"));
  EXPECT_NE(launched.find("algo:=sa_dqn solver:=pgd config:=" + config), std::string::npos)
      << launched;
  EXPECT_NE(launched.find("out_dir:=" + dir.file("out/runs/" + name + "_breakout_seed0") + " "),
            std::string::npos)
      << launched;
  const std::string yaml = read_file(config);
  EXPECT_NE(yaml.find("\nregularizer: pgd\nkappa: 0.05\npgd_hinge: per_sample\n"),
            std::string::npos)
      << yaml;
}

// --game-eps: a game where no swept eps meets the rule (Freeway's shipped DQN seeds) trains its
// robust agents at the eps given, and its eps file and configs say where the eps came from.
TEST(ReproduceScripts, GameEpsSetsTheEpsOfAGameTheRuleGivesNone) {
  test::ScratchDir dir("reproduce_game_eps");
  const std::string args = "--games Freeway --seeds 0 --agents sa_dqn_convex --kappa 0.05";
  test::ToolResult r = table3_stand_in(dir, args);
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_NE(r.out.find("reproduce_table3: Freeway: no eps of the grid made PGD-10 cost 80% for "
                       "every DQN seed; widen --eps-grid or set it (--game-eps Freeway=EPS)"),
            std::string::npos)
      << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "roslaunch.args")) << "nothing trained";
  r = table3_stand_in(dir, args + " --game-eps Freeway=0.4");
  EXPECT_NE(r.out.find("eps of MinAtar/Freeway-v1: 0.4 (--override; the rule's: none; "
                       "dqn_freeway_seed0 none, dqn_freeway_seed1 none)"),
            std::string::npos)
      << r.out;
  const std::string eps = read_file(dir.file("out/eps/Freeway.txt"));
  EXPECT_EQ(eps.substr(0, eps.find("\n# dqn_freeway_seed0: none")),
            "0.4\n# --override 0.4; the rule's eps: none")
      << eps;
  const std::string config =
      dir.file("out/configs/sa_dqn_convex_kappa0.05/MinAtar_Freeway-v1.yaml");
  EXPECT_NE(read_file(dir.file("roslaunch.args")).find("config:=" + config), std::string::npos);
  const std::string yaml = read_file(config);
  EXPECT_NE(yaml.find("eps 0.4 set by --game-eps, kappa 0.05)\n"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("\nrobust_eps: 0.4\n"), std::string::npos) << yaml;
}

// An interrupted script stops the training under way: timeout gives each training a process
// group of its own, which a signal to the script's group (Ctrl-C) does not reach. A stand-in
// roslaunch on PATH records the interrupt it gets. (SIGTERM here: a background job of a
// non-interactive shell starts with SIGINT ignored, which a script cannot trap.)
TEST(ReproduceScripts, AnInterruptedScriptStopsTheTrainingUnderWay) {
  test::ScratchDir dir("reproduce_interrupt");
  std::filesystem::create_directories(dir.path() / "bin");
  const std::string mark = dir.file("roslaunch.mark");
  write_executable(dir.file("bin/roslaunch"),
                   "echo started >> " + mark + "\ntrap 'echo interrupted >> " + mark +
                       "; exit 130' INT\nsleep 60 &\nwait\necho not-interrupted >> " + mark + "\n");
  const std::string cmd =
      table2_pendulum_call(dir, dir.file("out")) + " > " + dir.file("script.log") +
      " 2>&1 & pid=$!; " + "for i in $(seq 100); do [ -e " + mark +
      " ] && break; sleep 0.1; done; sleep 0.5; " +
      "kill -TERM -- -$pid; wait $pid; echo \"script exit $?\"; " +
      "for i in $(seq 50); do grep -q interrupted " + mark + " && break; sleep 0.1; done; " +
      "cat " + mark + " " + dir.file("script.log");
  const test::ToolResult r = test::run_tool("timeout -k 5 60 bash -c", "'" + cmd + "'");
  EXPECT_NE(r.out.find("script exit 130"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("started\ninterrupted\n"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("not-interrupted"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("reproduce_table2: interrupted: stopping the trainings under way"),
            std::string::npos)
      << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "out/runs/.running.ddpg_pendulum_seed0"))
      << "the list of trainings under way is cleared";
}

// Interrupted during its sweep phase, the script stops the sweep and what the sweep started
// (attack_sweep.py's evaluations and rs_train processes, its process group) and exits 130. The
// scripts are copied beside a stand-in attack_sweep.py (which starts a child, as it starts
// rs_train) and run with a stand-in roslaunch that finishes the training with a selected model.
// The child ignores SIGINT, as every process of a background job of a non-interactive shell
// does (a CI showed it): the group must get SIGTERM.
TEST(ReproduceScripts, AnInterruptedScriptStopsTheSweepUnderWayAndItsChildren) {
  namespace fs = std::filesystem;
  test::ScratchDir dir("reproduce_interrupt_sweep");
  const fs::path root = dir.path() / "root";
  fs::create_directories(dir.path() / "bin");
  fs::create_directories(root);
  fs::copy(std::string(SA_RL_SOURCE_DIR) + "/scripts", root / "scripts", fs::copy_options::recursive);
  fs::create_directory_symlink(std::string(SA_RL_SOURCE_DIR) + "/config", root / "config");
  const std::string mark = dir.file("sweep.mark"), child = dir.file("child.pid");
  {
    std::ofstream f(root / "scripts/attack_sweep.py");
    f << "import signal, subprocess, sys\n"
         "c = subprocess.Popen(['sleep', '60'], preexec_fn=lambda: signal.signal(signal.SIGINT, "
         "signal.SIG_IGN))\n"
         "open('" << child << "', 'w').write(str(c.pid))\n"
         "def stop(*_):\n"
         "    open('" << mark << "', 'a').write('sweep-interrupted\\n')\n"
         "    sys.exit(130)\n"
         "signal.signal(signal.SIGTERM, stop)\n"
         "open('" << mark << "', 'a').write('sweep-started\\n')\n"
         "c.wait()\n"
         "open('" << mark << "', 'a').write('sweep-not-interrupted\\n')\n";
  }
  write_finishing_roslaunch(dir.file("bin/roslaunch"),
                            "for a in \"$@\"; do case \"$a\" in out_dir:=*) b=\"${a#out_dir:=}\";; "
                            "esac; done; mkdir -p \"$b/best\" && echo '{}' > \"$b/best/state.json\"");
  // The killed child stays a zombie until whoever inherits it reaps it (a CI's init took over
  // 0.5 s once), and kill -0 succeeds on a zombie: gone is no process, or a zombie, within 10 s.
  const std::string child_gone_poll =
      "for i in $(seq 100); do case $(ps -o stat= -p $c) in \"\"|Z*) break;; esac; sleep 0.1; "
      "done; case $(ps -o stat= -p $c) in \"\"|Z*) echo child-gone;; *) echo child-alive;; esac";
  const std::string call = "PATH=" + dir.file("bin") + ":$PATH setsid bash " +
                           (root / "scripts/reproduce_table2.sh").string() +
                           " --envs InvertedPendulum-v2 --agents ddpg --seeds 0 --out " +
                           dir.file("out");
  const std::string cmd = call + " > " + dir.file("script.log") + " 2>&1 & pid=$!; " +
                          "for i in $(seq 150); do grep -q started " + mark +
                          " 2>/dev/null && break; sleep 0.1; done; sleep 0.5; " +
                          "kill -TERM -- -$pid; wait $pid; echo \"script exit $?\"; " +
                          "c=$(cat " + child + "); " + child_gone_poll + "; " +
                          "cat " + mark + " " + dir.file("script.log");
  const test::ToolResult r = test::run_tool("timeout -k 5 60 bash -c", "'" + cmd + "'");
  EXPECT_NE(r.out.find("script exit 130"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("sweep-started\nsweep-interrupted\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("child-gone"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("sweep-not-interrupted"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("reproduce_table2: interrupted: stopping the trainings under way"),
            std::string::npos)
      << r.out;
  EXPECT_FALSE(fs::exists(dir.path() / "out/sweeps/.running.ddpg_pendulum_seed0"))
      << "the list of sweeps under way is cleared";
}

// A training resumed over several invocations is timed whole: walltimes.txt gets the sum of its
// segments (here one interrupted, one that finishes: a stand-in roslaunch writes the run's
// state.json with every step done).
TEST(ReproduceScripts, AResumedTrainingsWallTimeIsTheSumOfItsSegments) {
  test::ScratchDir dir("reproduce_segments");
  std::filesystem::create_directories(dir.path() / "bin");
  const std::string mark = dir.file("roslaunch.mark");
  write_executable(dir.file("waits"), "echo started >> " + mark +
                                          "\ntrap 'kill $!; exit 130' INT\nsleep 60 &\nwait\n");
  write_finishing_roslaunch(dir.file("finishes"), "sleep 1");
  const std::string call = table2_pendulum_call(dir, dir.file("out"));
  const std::string cmd =
      "cp " + dir.file("waits") + " " + dir.file("bin/roslaunch") + "; " + call + " > " +
      dir.file("first.log") + " 2>&1 & pid=$!; for i in $(seq 100); do [ -e " + mark +
      " ] && break; sleep 0.1; done; sleep 1.2; kill -TERM -- -$pid; wait $pid; " + "cp " +
      dir.file("finishes") + " " + dir.file("bin/roslaunch") + "; " + call + " > " +
      dir.file("second.log") + " 2>&1; echo \"second exit $?\"; cat " +
      dir.file("out/runs/walltimes.txt");
  const test::ToolResult r = test::run_tool("timeout -k 5 60 bash -c", "'" + cmd + "'");
  EXPECT_NE(r.out.find("second exit 0"), std::string::npos) << r.out;
  std::smatch m;
  const std::string out = r.out;
  ASSERT_TRUE(std::regex_search(
      out, m, std::regex("ddpg_pendulum_seed0 (\\d+) s rc=0 \\(2 segments: (\\d+)\\+(\\d+)\\)\n")))
      << r.out;
  EXPECT_EQ(std::stoi(m[1]), std::stoi(m[2]) + std::stoi(m[3]));
  EXPECT_GE(std::stoi(m[2]), 1) << "the interrupted segment ran over a second";
  EXPECT_GE(std::stoi(m[3]), 1) << "the finishing segment sleeps a second";
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "out/runs/.seconds.ddpg_pendulum_seed0"))
      << "the segments are cleared once recorded";
}

// A segment whose invocation died with it (a machine restart, or SIGKILL to the script and its
// training alike) leaves its listing behind; the next invocation times that segment to the last
// write of the run's log and keeps it, so walltimes.txt still holds the whole training.
TEST(ReproduceScripts, ASegmentCutWithItsScriptIsTimedToItsLogsLastWrite) {
  test::ScratchDir dir("reproduce_cut");
  std::filesystem::create_directories(dir.path() / "bin");
  const std::string mark = dir.file("roslaunch.mark");
  write_executable(dir.file("writes_then_hangs"),
                   "echo started >> " + mark + "\nsleep 2\necho progress\nsleep 60\n");
  write_finishing_roslaunch(dir.file("finishes"), "sleep 1");
  const std::string out = dir.file("out");
  const std::string call = table2_pendulum_call(dir, out);
  const std::string listing = out + "/runs/.running.ddpg_pendulum_seed0";
  // The script dies first, then the training's own group (timeout's), as in a power cut; the
  // listing's pid is a dead one when the next invocation reads it.
  const std::string cmd =
      "cp " + dir.file("writes_then_hangs") + " " + dir.file("bin/roslaunch") + "; " + call +
      " > " + dir.file("first.log") + " 2>&1 & pid=$!; for i in $(seq 100); do [ -e " + mark +
      " ] && break; sleep 0.1; done; sleep 4; read -r tpid began < " + listing +
      "; kill -KILL -- -$pid; kill -KILL -- -$tpid; wait $pid; sleep 0.5; " + "cp " +
      dir.file("finishes") + " " + dir.file("bin/roslaunch") + "; " + call + " > " +
      dir.file("second.log") + " 2>&1; echo \"second exit $?\"; cat " + dir.file("second.log") +
      " " + out + "/runs/walltimes.txt";
  const test::ToolResult r = test::run_tool("timeout -k 5 60 bash -c", "'" + cmd + "'");
  EXPECT_NE(r.out.find("second exit 0"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("training ddpg_pendulum_seed0's last segment was cut without its script"),
            std::string::npos)
      << r.out;
  std::smatch m;
  const std::string text = r.out;
  ASSERT_TRUE(std::regex_search(
      text, m,
      std::regex("ddpg_pendulum_seed0 (\\d+) s rc=0 \\(2 segments: (\\d+)\\+(\\d+); 1 cut "
                 "without the script, timed to the log's last write\\)\n")))
      << r.out;
  EXPECT_EQ(std::stoi(m[1]), std::stoi(m[2]) + std::stoi(m[3]));
  // The log's last write came 2 s in, the kill ~4 s in: the cut segment is the former.
  EXPECT_GE(std::stoi(m[2]), 1) << r.out;
  EXPECT_LE(std::stoi(m[2]), 3) << r.out;
  EXPECT_GE(std::stoi(m[3]), 1) << "the finishing segment sleeps a second";
  EXPECT_FALSE(std::filesystem::exists(out + "/runs/.cut.ddpg_pendulum_seed0"));
}

// The script is parsed whole before it runs: rewriting it while a training is under way (lines
// added at its top, as an edit would) does not change what the run does next. A copy of the
// scripts directory (the others linked) is edited, so that the repository's is not.
TEST(ReproduceScripts, EditingTheScriptWhileItRunsDoesNotChangeTheRun) {
  test::ScratchDir dir("reproduce_edit");
  std::filesystem::create_directories(dir.path() / "bin");
  std::filesystem::create_directories(dir.path() / "root/scripts");
  const std::filesystem::path source(SA_RL_SOURCE_DIR);
  for (const auto& entry : std::filesystem::directory_iterator(source / "scripts")) {
    const std::filesystem::path to = dir.path() / "root/scripts" / entry.path().filename();
    if (entry.path().filename() == "reproduce_table2.sh")
      std::filesystem::copy_file(entry.path(), to);
    else
      std::filesystem::create_symlink(entry.path(), to);
  }
  for (const char* d : {"config", "launch", "models", "test"})
    std::filesystem::create_directory_symlink(source / d, dir.path() / "root" / d);
  const std::string mark = dir.file("roslaunch.mark");
  write_finishing_roslaunch(dir.file("bin/roslaunch"), "echo started >> " + mark + "\nsleep 2");
  const std::string script = dir.file("root/scripts/reproduce_table2.sh");
  const std::string call =
      "PATH=" + dir.file("bin") + ":$PATH bash " + script +
      " --envs InvertedPendulum-v2 --agents ddpg --seeds 0 --train-only --out " + dir.file("out");
  // The edit rewrites the file in place (same inode, as `cat >` or an editor saving over it).
  const std::string cmd =
      call + " > " + dir.file("run.log") + " 2>&1 & pid=$!; " + "for i in $(seq 100); do [ -e " +
      mark + " ] && break; sleep 0.1; done; " +
      "{ for i in $(seq 40); do echo \"echo edited-line-$i ran\"; done; cat " + script + "; } > " +
      dir.file("edited") + "; cat " + dir.file("edited") + " > " + script +
      "; wait $pid; echo \"exit $?\"; cat " + dir.file("run.log");
  const test::ToolResult r = test::run_tool("timeout -k 5 60 bash -c", "'" + cmd + "'");
  EXPECT_NE(r.out.find("exit 0"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("trained ddpg_pendulum_seed0"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("edited-line"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("started\nstarted"), std::string::npos) << r.out;
  EXPECT_NE(read_file(script).find("echo edited-line-1 ran"), std::string::npos) << "edited";
}

// A run already under way in another invocation is not trained twice into one directory.
TEST(ReproduceScripts, ARunUnderWayInAnotherInvocationIsNotStartedAgain) {
  test::ScratchDir dir("reproduce_twice");
  std::filesystem::create_directories(dir.path() / "bin");
  const std::string mark = dir.file("roslaunch.mark");
  write_executable(
      dir.file("bin/roslaunch"),
      "echo started >> " + mark + "\ntrap 'kill $!; exit 130' INT\nsleep 60 &\nwait\n");
  const std::string call = table2_pendulum_call(dir, dir.file("out"));
  const std::string cmd =
      call + " > " + dir.file("first.log") + " 2>&1 & pid=$!; " + "for i in $(seq 100); do [ -e " +
      mark + " ] && break; sleep 0.1; done; " + call + " > " + dir.file("second.log") +
      " 2>&1; echo \"second exit $?\"; " + "kill -TERM -- -$pid; wait $pid; cat " +
      dir.file("second.log") + " " + mark;
  const test::ToolResult r = test::run_tool("timeout -k 5 60 bash -c", "'" + cmd + "'");
  EXPECT_EQ(r.out.find("second exit 0"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("training ddpg_pendulum_seed0 is under way in another invocation"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(r.out.find("started\nstarted"), std::string::npos) << "one training only: " << r.out;
}

}  // namespace
}  // namespace sa_rl
