// Runs scripts/train_report.py as a user would on a checkpoint's train_stats.csv: the curve's rows
// come out once per iteration in order (a row written twice keeps its last version), the PNG is
// written, and bad sources are refused with the reason.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "sa_rl/common/atomic_file.h"
#include "tool_runner.h"

namespace sa_rl {
namespace {

const char* kHeader =
    "iteration,policy_version,env_steps,seconds,steps_per_second,mean_return,episodes,"
    "policy_loss,value_loss,entropy,approx_kl,clip_fraction,update_seconds,sa_regularizer,"
    "sa_eps,sa_seconds,actors,regrants,updates,update_ratio,replay_size,q_mean,atla_role\n";
// What the report writes: the numeric columns (an ATLA run's rows are the agent's).
const char* kReportHeader =
    "iteration,policy_version,env_steps,seconds,steps_per_second,mean_return,episodes,"
    "policy_loss,value_loss,entropy,approx_kl,clip_fraction,update_seconds,sa_regularizer,"
    "sa_eps,sa_seconds,actors,regrants,updates,update_ratio,replay_size,q_mean\n";

std::string row(int iteration, double mean_return, double sa_eps, const std::string& role = "") {
  std::ostringstream r;
  r << iteration << ',' << iteration << ',' << iteration * 1024 << ',' << iteration * 0.5
    << ",2048,";
  if (mean_return == mean_return) r << mean_return;  // NaN: empty, as the learner writes it
  r << ",3,-0.01,0.5,1.2,0.01,0.1,0.04,0.02," << sa_eps << ",0.01,1,0,0,0,0,0," << role << "\n";
  return r.str();
}

test::ToolResult report(const std::string& args) {
  return test::run_tool("/usr/bin/python3 " + std::string(TOOL_PATH), args);
}

TEST(TrainReport, RowsOncePerIterationInOrderAndAPicture) {
  test::ScratchDir dir("train_report");
  const std::filesystem::path run = dir.path() / "run";
  std::filesystem::create_directories(run);
  // Iteration 3 twice (its last version counts), one without a finished episode.
  write_file_atomically((run / "train_stats.csv").string(),
                        std::string(kHeader) + row(1, 10, 0.01) + row(2, 20, 0.02) +
                            row(3, 25, 0.03) + row(3, 30, 0.03) + row(4, 0.0 / 0.0, 0.04) +
                            row(5, -40, 0.0, "adversary"));
  const test::ToolResult r = report(run.string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("4 rows, iterations 1-4"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("last finite mean return 30.0"), std::string::npos) << r.out;
  const std::filesystem::path out = dir.path() / "run_train_report";
  std::ifstream csv(out / "train_report.csv");
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line + "\n", kReportHeader);
  std::vector<std::string> firsts;
  std::string third;
  while (std::getline(csv, line)) {
    firsts.push_back(line.substr(0, line.find(',')));
    if (firsts.back() == "3") third = line;
  }
  // Iteration 5 (an ATLA adversary's, its return the negated task return) is not the agent's.
  EXPECT_EQ(firsts, (std::vector<std::string>{"1", "2", "3", "4"}));
  EXPECT_NE(third.find(",30,"), std::string::npos) << third;
  std::ifstream png(out / "train_report.png", std::ios::binary);
  std::string signature(8, '\0');
  png.read(&signature[0], 8);
  EXPECT_EQ(signature, std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_GT(std::filesystem::file_size(out / "train_report.png"), 10000u);
}

TEST(TrainReport, BadSourcesAreRefusedWithTheReason) {
  test::ScratchDir dir("train_report_bad");
  std::filesystem::create_directories(dir.path() / "empty");
  test::ToolResult r = report((dir.path() / "empty").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("no train_stats.csv"), std::string::npos) << r.out;
  r = report((dir.path() / "nothing_here").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("no such directory or bag"), std::string::npos) << r.out;
  std::filesystem::create_directories(dir.path() / "other");
  write_file_atomically((dir.path() / "other" / "train_stats.csv").string(), "a,b\n1,2\n");
  r = report((dir.path() / "other").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("not a learner's train_stats.csv"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace sa_rl
