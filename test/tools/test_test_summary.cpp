// scripts/test_summary.py, the last line of `./sarl test` and CI: counts over catkin's JUnit
// files, and each failure with the head of its message (the result files go with the clone).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "tool_runner.h"

namespace sa_rl {
namespace {

test::ToolResult summarize(const std::string& dir) {
  return test::run_tool("/usr/bin/python3 " + std::string(TOOL_PATH), dir);
}

void write(const std::filesystem::path& path, const std::string& text) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream(path) << text;
}

TEST(TestSummary, CountsEveryCaseAndPrintsEachFailureWithItsMessage) {
  test::ScratchDir dir("test_summary");
  write(dir.path() / "sa_rl/gtest-a.xml",
        "<?xml version=\"1.0\"?><testsuites><testsuite name=\"A\">"
        "<testcase classname=\"A\" name=\"Passes\"/>"
        "<testcase classname=\"A\" name=\"Fails\"><failure message=\"a.cpp:3&#10;Expected "
        "equality\">a.cpp:3&#10;Expected equality&#10;  x: 1&#10;  y: 2</failure></testcase>"
        "<testcase classname=\"A\" name=\"Skips\"><skipped/></testcase>"
        "</testsuite></testsuites>");
  write(dir.path() / "sa_rl/rostest-b.xml",
        "<?xml version=\"1.0\"?><testsuite name=\"B\">"
        "<testcase classname=\"B\" name=\"Errs\"><error message=\"node died\"/></testcase>"
        "<testcase classname=\"B\" name=\"Passes\"/></testsuite>");
  const test::ToolResult r = summarize(dir.path().string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.out,
            "FAILED: A.Fails (gtest-a.xml)\n"
            "    a.cpp:3\n    Expected equality\n      x: 1\n      y: 2\n"
            "FAILED: B.Errs (rostest-b.xml)\n    node died\n"
            "1 skipped (each says why in its result file)\n"
            "2 passed, 2 failed\n");
}

TEST(TestSummary, ALongMessageIsCutToItsHeadNamingTheFile) {
  test::ScratchDir dir("test_summary_long");
  std::string text;
  for (int i = 0; i < 100; ++i) text += "line " + std::to_string(i) + "&#10;";
  const std::filesystem::path file = dir.path() / "gtest-long.xml";
  write(file, "<testsuite><testcase classname=\"L\" name=\"Long\"><failure>" + text +
                  "</failure></testcase></testsuite>");
  const test::ToolResult r = summarize(dir.path().string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("    line 39\n    ... (60 more lines in " + file.string() + ")\n"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(r.out.find("line 40\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("0 passed, 1 failed\n"), std::string::npos);
}

TEST(TestSummary, AllPassedExitsZeroAndNoFilesIsAFailure) {
  test::ScratchDir dir("test_summary_pass");
  write(dir.path() / "gtest-ok.xml",
        "<testsuite><testcase classname=\"O\" name=\"K\"/></testsuite>");
  const test::ToolResult ok = summarize(dir.path().string());
  EXPECT_EQ(ok.exit_code, 0);
  EXPECT_EQ(ok.out, "1 passed, 0 failed\n");
  test::ScratchDir empty("test_summary_empty");
  std::filesystem::create_directories(empty.path());
  const test::ToolResult none = summarize(empty.path().string());
  EXPECT_EQ(none.exit_code, 1);
  EXPECT_EQ(none.out, "no test result files found\n0 passed, 0 failed\n");
}

}  // namespace
}  // namespace sa_rl
