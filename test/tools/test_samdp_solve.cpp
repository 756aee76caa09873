// Runs the samdp_solve executable as a user would.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "tool_runner.h"

namespace {

using Result = sa_rl::test::ToolResult;

Result run(const std::string& args) { return sa_rl::test::run_tool(TOOL_PATH, args); }

std::string temp_path(const std::string& name) {
  return std::filesystem::temp_directory_path() /
         ("sa_rl_tool_" + std::to_string(::getpid()) + "_" + name);
}

TEST(SamdpSolve, JsonForTheUniformPolicy) {
  const Result r =
      run("--model config/samdp/toy3.yaml --policy config/samdp/toy3_policies/uniform.yaml --json");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* s : {"S1", "S2", "S3"}) {
    EXPECT_NEAR(j["V"][s].get<double>(), 50.0, 0.01);
    EXPECT_NEAR(j["V_adv"][s].get<double>(), 50.0, 0.01);
    EXPECT_TRUE(j["adversary"][s].is_string());
  }
}

TEST(SamdpSolve, DefaultsToTheMdpOptimalPolicy) {
  const Result r = run("--model config/samdp/toy3.yaml --json");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["policy_source"], "optimal policy of the MDP");
  EXPECT_NEAR(j["V"]["S1"].get<double>(), 100.0, 0.01);
  EXPECT_NEAR(j["V_adv"]["S1"].get<double>(), 0.0, 0.01);
  EXPECT_EQ(j["adversary"]["S1"], "S2");
}

TEST(SamdpSolve, ReadableTable) {
  const Result r =
      run("--model config/samdp/toy3.yaml --policy config/samdp/toy3_policies/always_a1.yaml");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("V_adv"), std::string::npos);
  EXPECT_NE(r.out.find("S2"), std::string::npos);
  EXPECT_NE(r.out.find("100.0000"), std::string::npos);
}

TEST(SamdpSolve, GridHasEveryPoint) {
  const std::string out = temp_path("grid.csv");
  const Result r = run("--model config/samdp/toy3.yaml --grid " + out + " --threshold 1e-6");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  std::ifstream in(out);
  std::string header, line;
  std::getline(in, header);
  EXPECT_EQ(header, "p11,p21,p31,S1,S2,S3");
  int rows = 0;
  bool found_corner = false;
  while (std::getline(in, line)) {
    ++rows;
    // p = (1, 1, 1): V-tilde = (0, 100, 100).
    if (line.rfind("1,1,1,", 0) == 0) {
      found_corner = true;
      double v1, v2, v3;
      ASSERT_EQ(std::sscanf(line.c_str(), "1,1,1,%lf,%lf,%lf", &v1, &v2, &v3), 3);
      EXPECT_NEAR(v1, 0.0, 0.01);
      EXPECT_NEAR(v2, 100.0, 0.01);
      EXPECT_NEAR(v3, 100.0, 0.01);
    }
  }
  EXPECT_EQ(rows, 3 * 101 * 101);
  EXPECT_TRUE(found_corner);
  std::remove(out.c_str());
}

TEST(SamdpSolve, BadInputExitsWithTwoAndWritesNothing) {
  const std::string model = temp_path("bad.yaml");
  std::ofstream(model) << "gamma: 1.5\nstates: [S1]\nactions: [A1]\n";
  const std::string out = temp_path("never.csv");
  Result r = run("--model " + model + " --grid " + out);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.out, "samdp_solve: error: " + model +
                       ": gamma: expected a discount factor in [0, 1), got \"1.5\"\n");
  EXPECT_FALSE(std::filesystem::exists(out));

  // --grid needs the toy's shape: refused before any work.
  const std::string four = temp_path("four.yaml");
  std::ofstream(four)
      << "gamma: 0.5\nstates: [a, b, c, d]\nactions: [x, y]\ntransitions:\n"
      << "  - {s: a, a: x, next: a, p: 1, r: 0}\n  - {s: a, a: y, next: a, p: 1, r: 0}\n"
      << "  - {s: b, a: x, next: a, p: 1, r: 0}\n  - {s: b, a: y, next: a, p: 1, r: 0}\n"
      << "  - {s: c, a: x, next: a, p: 1, r: 0}\n  - {s: c, a: y, next: a, p: 1, r: 0}\n"
      << "  - {s: d, a: x, next: a, p: 1, r: 0}\n  - {s: d, a: y, next: a, p: 1, r: 0}\n"
      << "perturbation: {a: [a], b: [b], c: [c], d: [d]}\n";
  r = run("--model " + four + " --json");
  EXPECT_EQ(r.exit_code, 0) << r.out;
  r = run("--model " + four + " --grid " + out);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("--grid needs 3 states and 2 actions"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(out));

  r = run("--model /nonexistent.yaml");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.out, "samdp_solve: error: /nonexistent.yaml: cannot open file\n");
  r = run("--modle config/samdp/toy3.yaml");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("unknown option --modle"), std::string::npos);
  r = run("");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("missing option --model"), std::string::npos);
  std::remove(model.c_str());
  std::remove(four.c_str());
}

}  // namespace
