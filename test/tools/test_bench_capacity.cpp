// Runs scripts/bench_capacity.py as a user would, on two actors and a short window: the real
// learner and actor nodes, the learner's ingest counters read from /diagnostics. Every step that
// reached the learner's handler is one it accounted for (none refused, none lost), and the
// report has the figures the docs' capacity table is made of.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "tool_runner.h"

namespace sa_rl {
namespace {

TEST(BenchCapacity, EveryStepTheLearnerReceivedIsAccountedFor) {
  test::ScratchDir dir("bench_capacity");
  const test::ToolResult r = test::run_tool(
      "/usr/bin/python3 " + std::string(TOOL_PATH),
      "--actors 2 --algos ddpg ppo --window 3 --out " + dir.path().string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  std::ifstream f(dir.path() / "bench_capacity.json");
  const nlohmann::json runs = nlohmann::json::parse(f);
  ASSERT_EQ(runs.size(), 2u);
  for (const auto& run : runs) {
    SCOPED_TRACE(run["algo"].get<std::string>());
    EXPECT_EQ(run["live_actors"], 2);
    EXPECT_FALSE(run["netns"].get<bool>());
    ASSERT_EQ(run["actor_hosts"].size(), 1u);  // without --netns, on loopback with the learner
    EXPECT_EQ(run["actor_hosts"][0], "localhost");
    EXPECT_GT(run["steps_received"].get<double>(), 0);
    // One diagnostics snapshot: at most a chunk in the handler between the two counts.
    EXPECT_NEAR(run["steps_accounted"].get<double>(), run["steps_received"].get<double>(), 2048);
    EXPECT_TRUE(run["rejected"].empty()) << run["rejected"].dump();
    EXPECT_GT(run["handler_seconds_per_chunk"].get<double>(), 0);
    EXPECT_GE(run["chunk_latency_max_seconds"].get<double>(),
              run["chunk_latency_mean_seconds"].get<double>());
    EXPECT_GT(run["learner_rss_mb"].get<double>(), 1);
  }
  EXPECT_NE(r.out.find("refused"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace sa_rl
