// Runs rs_train as a user would, on the committed pendulum checkpoint.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <tuple>

#include "sa_rl/nn/network_json.h"
#include "tool_runner.h"

namespace sa_rl {
namespace {

using Result = sa_rl::test::ToolResult;

const std::string kCheckpoint = sa_rl::test::fixture("ppo_pendulum");

Result run(const std::string& args) { return sa_rl::test::run_tool(TOOL_PATH, args); }

class RsTrainTest : public ::testing::Test {
 protected:
  sa_rl::test::ScratchDir scratch_{"rs_train"};
  const std::filesystem::path& dir_ = scratch_.path();
};

TEST_F(RsTrainTest, WritesACriticOverStateAndActionAndAReport) {
  // The output's directory does not exist yet: rs_train makes it.
  const std::string out = (dir_ / "critics" / "q.json").string();
  const Result r = run("--checkpoint " + kCheckpoint +
                       " --env InvertedPendulum-v2 --eps 0.1 --lambda 3 --iterations 3 --steps 256 "
                       "--seed 4 --out " +
                       out + " __name:=rs_train __log:=/tmp/ignored.log");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("wrote " + out), std::string::npos) << r.out;
  const nn::NetworkFile q = nn::load_network_file(out);
  EXPECT_EQ(q.network.input_size(), 4 + 1);  // pendulum: 4 observations, 1 action
  EXPECT_EQ(q.network.output_size(), 1);
  std::ifstream in(out + ".report.json");
  const nlohmann::json report = nlohmann::json::parse(in);
  EXPECT_EQ(report["env"], "InvertedPendulum-v2");
  EXPECT_DOUBLE_EQ(report["eps"].get<double>(), 0.1);
  EXPECT_DOUBLE_EQ(report["lambda"].get<double>(), 3.0);
  EXPECT_EQ(report["seed"], 4);
  EXPECT_EQ(report["td_loss"].size(), 3u);
  EXPECT_EQ(report["robust_loss"].size(), 3u);
  for (const auto& f : std::filesystem::directory_iterator(dir_ / "critics"))
    EXPECT_EQ(f.path().string().find(".tmp"), std::string::npos) << f.path() << " left behind";
}

std::string file_text(const std::filesystem::path& p) {
  std::ifstream in(p);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// --grid trains the sweep's critics on rollouts collected once, on several threads: each critic
// file is byte for byte the one trained alone with its eps, lambda and the seed.
TEST_F(RsTrainTest, AGridOfCriticsEqualsEachTrainedAlone) {
  const std::string common = "--checkpoint " + kCheckpoint +
                             " --env InvertedPendulum-v2 --iterations 3 --steps 256 --seed 4";
  const Result g = run(common + " --grid 0.05:1,0.2:0.3,0:1,0.1:10 --threads 3 --out " +
                       (dir_ / "grid").string());
  ASSERT_EQ(g.exit_code, 0) << g.out;
  EXPECT_NE(g.out.find("4 critics on 3 threads"), std::string::npos) << g.out;
  for (const auto& [eps, lambda, name] : {std::tuple<std::string, std::string, std::string>{
                                              "0.05", "1", "critic_eps0.05_lambda1.json"},
                                          {"0.2", "0.3", "critic_eps0.2_lambda0.3.json"},
                                          {"0", "1", "critic_eps0_lambda1.json"},
                                          {"0.1", "10", "critic_eps0.1_lambda10.json"}}) {
    SCOPED_TRACE(name);
    const std::string alone = (dir_ / ("alone_" + name)).string();
    const Result r = run(common + " --eps " + eps + " --lambda " + lambda + " --out " + alone);
    ASSERT_EQ(r.exit_code, 0) << r.out;
    ASSERT_TRUE(std::filesystem::exists(dir_ / "grid" / name));
    EXPECT_EQ(file_text(dir_ / "grid" / name), file_text(alone));
    std::ifstream in((dir_ / "grid" / name).string() + ".report.json");
    const nlohmann::json report = nlohmann::json::parse(in);
    EXPECT_DOUBLE_EQ(report["eps"].get<double>(), std::stod(eps));
    EXPECT_DOUBLE_EQ(report["lambda"].get<double>(), std::stod(lambda));
    std::ifstream in_alone(alone + ".report.json");
    const nlohmann::json report_alone = nlohmann::json::parse(in_alone);
    EXPECT_EQ(report["td_loss"], report_alone["td_loss"]);
    EXPECT_EQ(report["robust_loss"], report_alone["robust_loss"]);
  }
}

// A DDPG checkpoint: the SA-DDPG reference's policy evaluation of the deterministic actor, with
// the action box scaled by action_std from a state_stats file.
TEST_F(RsTrainTest, DeterministicPolicyGetsTheDdpgReferenceVersion) {
  const std::string out = (dir_ / "q_ddpg.json").string();
  const Result r = run("--checkpoint " + sa_rl::test::fixture("ddpg_pendulum_checkpoint") +
                       " --env InvertedPendulum-v2 --eps 0.1 --lambda 0.3 --sample-size 2000"
                       " --updates 300 --wait 100 --ramp 100 --lr 1e-3 --state-stats " +
                       sa_rl::test::fixture("ddpg_pendulum_stats.yaml") + " --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nn::NetworkFile q = nn::load_network_file(out);
  EXPECT_EQ(q.network.input_size(), 5);
  std::ifstream in(out + ".report.json");
  const nlohmann::json report = nlohmann::json::parse(in);
  EXPECT_EQ(report["policy"], "deterministic");
  EXPECT_EQ(report["updates"], 300);
  EXPECT_NEAR(report["action_scale"][0].get<double>(), 0.601304, 1e-6);
  // Before the ramp no robustness term; after it, the bound's width is there and penalized.
  EXPECT_EQ(report["robust_loss"].front().get<double>(), 0.0);
  EXPECT_GT(report["robust_loss"].back().get<double>(), 0.0);
  EXPECT_LT(report["td_loss"].back().get<double>(), report["td_loss"].front().get<double>());
}

TEST_F(RsTrainTest, BadInputIsRefusedBeforeTraining) {
  const std::string out = (dir_ / "q.json").string();
  const struct {
    std::string args, message;
  } cases[] = {
      {"--env Hopper-v3",
       "option --env Hopper-v3: the checkpoint was trained on InvertedPendulum-v2"},
      {"--env Nope-v0", "Nope-v0"},
      {"--env InvertedPendulum-v2 --eps -1", "option --eps: expected a number >= 0"},
      {"--env InvertedPendulum-v2 --steps 30", "option --steps"},
      {"--env InvertedPendulum-v2 --iterations 0", "option --iterations"},
      {"--env InvertedPendulum-v2 --grid 0.1", "option --grid 0.1: '0.1' has no ':'"},
      {"--env InvertedPendulum-v2 --grid 0.1:1,", "option --grid 0.1:1,: '' has no ':'"},
      {"--env InvertedPendulum-v2 --grid 0.1:x", "'0.1:x' is not two numbers"},
      {"--env InvertedPendulum-v2 --grid 0.1:-1", "'0.1:-1' has a negative or infinite number"},
      {"--env InvertedPendulum-v2 --grid 0.1:1 --eps 0.1", "drop --eps and --lambda"},
      {"--env InvertedPendulum-v2 --threads 0",
       "option --threads: expected an integer in [1, 256]"},
  };
  for (const auto& c : cases) {
    const Result r = run("--checkpoint " + kCheckpoint + " --out " + out + " " + c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.out;
    EXPECT_NE(r.out.find(c.message), std::string::npos) << c.args << "\n" << r.out;
    EXPECT_FALSE(std::filesystem::exists(out)) << c.args;
  }
  const Result unwritable =
      run("--checkpoint " + kCheckpoint + " --env InvertedPendulum-v2 --out /proc/sa_rl/q.json");
  EXPECT_EQ(unwritable.exit_code, 2) << unwritable.out;
  EXPECT_NE(unwritable.out.find("option --out /proc/sa_rl/q.json: cannot write in /proc/sa_rl"),
            std::string::npos)
      << unwritable.out;
}

}  // namespace
}  // namespace sa_rl
