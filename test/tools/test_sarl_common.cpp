// scripts/sarl_common.py's private masters, as attack_sweep.py and bench_graph.py use them: each
// answers before it is handed out, however slowly rosmaster starts (a roslaunch finding no master
// would start its own on the port), and one that dies is an error naming it.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "tool_runner.h"

namespace sa_rl {
namespace {

// A stand-in rosmaster on PATH: `body` (bash), given the real rosmaster as $REAL.
std::string stand_in(const test::ScratchDir& dir, const std::string& body) {
  std::filesystem::create_directories(dir.path() / "bin");
  const test::ToolResult real = test::run_tool("command -v rosmaster", "", false);
  EXPECT_EQ(real.exit_code, 0) << "no rosmaster on PATH";
  {
    std::ofstream f(dir.file("bin/rosmaster"));
    f << "#!/bin/bash\nREAL=" << real.out.substr(0, real.out.find('\n')) << "\n" << body << "\n";
  }
  std::filesystem::permissions(dir.file("bin/rosmaster"), std::filesystem::perms::owner_all);
  return "PATH=" + dir.file("bin") + ":$PATH ";
}

test::ToolResult python(const std::string& env, const std::string& code) {
  return test::run_tool(env + "timeout -k 5 120 /usr/bin/python3 -c",
                        "'import sys, xmlrpc.client; sys.path.insert(0, \"" +
                            std::string(SA_RL_SOURCE_DIR) + "/scripts\"); " + code + "'");
}

TEST(PrivateMasters, EachAnswersWhenHandedOutHoweverSlowlyRosmasterStarts) {
  test::ScratchDir dir("private_masters_slow");
  const std::string env = stand_in(dir, "sleep 2.5\nexec \"$REAL\" \"$@\"");
  const test::ToolResult r = python(
      env,
      "from sarl_common import private_masters\n"
      "with private_masters(2) as uris:\n"
      "    print(len(set(uris)), [xmlrpc.client.ServerProxy(u).getPid(\"/t\")[0] for u in uris])");
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(r.out, "2 [1, 1]\n");
}

// A master that exits, or never answers, is an error naming it; nothing is handed out.
TEST(PrivateMasters, OneThatDoesNotComeUpIsAnErrorNamingIt) {
  const struct {
    const char *name, *body, *timeout, *message;
  } cases[] = {
      {"exits", "exit 3", "", "exited with code 3 before answering (was its port taken?)"},
      {"silent", "exec sleep 30", ", timeout=1.0", "did not answer within 1 s"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    test::ScratchDir dir(std::string("private_masters_") + c.name);
    const test::ToolResult r = python(stand_in(dir, c.body),
                                      "from sarl_common import private_masters, MasterError\n"
                                      "try:\n"
                                      "    with private_masters(1" +
                                          std::string(c.timeout) +
                                          ") as uris:\n"
                                          "        print(\"handed out\", uris)\n"
                                          "except MasterError as e:\n"
                                          "    print(e)");
    EXPECT_EQ(r.exit_code, 0) << r.out;
    EXPECT_NE(r.out.find(c.message), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find("handed out"), std::string::npos) << r.out;
  }
}

}  // namespace
}  // namespace sa_rl
