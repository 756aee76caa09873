// Runs the sarl_env executable as a user would.
#include <gtest/gtest.h>

#include <cstdio>
#include <nlohmann/json.hpp>

#include "tool_runner.h"

namespace {

using Result = sa_rl::test::ToolResult;

Result run(const std::string& args, bool with_stderr = true) {
  return sa_rl::test::run_tool(TOOL_PATH, args, with_stderr);
}

TEST(SarlEnv, JsonSummary) {
  const Result r = run("--env Hopper-v3 --policy random --episodes 3 --seed 0 --json", false);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["env"], "Hopper-v3");
  EXPECT_EQ(j["obs_dim"], 11);
  EXPECT_EQ(j["act_dim"], 3);
  EXPECT_EQ(j["episodes"], 3);
  EXPECT_GT(j["mean_length"].get<double>(), 5);
  EXPECT_GT(j["steps_per_s"].get<double>(), 0);
  EXPECT_TRUE(j["mean_return"].is_number());
  // Same seed, same episodes.
  const auto again = nlohmann::json::parse(
      run("--env Hopper-v3 --policy random --episodes 3 --seed 0 --json", false).out);
  EXPECT_EQ(j["returns"], again["returns"]);
}

TEST(SarlEnv, ZeroPolicyFromTheStartPose) {
  const Result r =
      run("--env Walker2d-v3 --policy zero --no-reset-noise --episodes 2 --json", false);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["mean_length"].get<double>(), 131.0);
  EXPECT_NEAR(j["mean_return"].get<double>(), 121.942967, 1e-5);
}

TEST(SarlEnv, BadInput) {
  Result r = run("--env Hopper-v9");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("unknown environment 'Hopper-v9' (environments: Hopper-v3, Walker2d-v3"),
            std::string::npos);
  r = run("--env Hopper-v3 --policy smart");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("--policy: expected zero or random"), std::string::npos);
  r = run("--env Hopper-v3 --episodes 0");
  EXPECT_EQ(r.exit_code, 2);
  r = run("--env Hopper-v3 --contact-forces maybe");
  EXPECT_EQ(r.exit_code, 2);
  r = run("");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("missing option --env"), std::string::npos);
}

}  // namespace
