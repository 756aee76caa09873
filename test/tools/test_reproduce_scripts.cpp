// scripts/reproduce_table{1,2,3}.sh refuse bad arguments before any work: exit 2, a message
// naming the option and what it allows, and nothing written (OUT is not even created).
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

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
     "--iterations, --actors, --out, --sweep-args)"},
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
    {"reproduce_table3", "--eps-grid '0.1 1.5'",
     "reproduce_table3: --eps-grid: 1.5: expected numbers in (0, 1]"},
    {"reproduce_table3", "--episodes 0", "reproduce_table3: --episodes: 0 is not an integer >= 1"},
    {"reproduce_table3", "--seeds 'a'", "reproduce_table3: --seeds: a is not an integer >= 0"},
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

}  // namespace
}  // namespace sa_rl
