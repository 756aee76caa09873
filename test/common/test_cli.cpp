#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "sa_rl/common/cli.h"
#include "sa_rl/common/error.h"

namespace sa_rl {
namespace {

// Parses `args` (argv[0] added) with the options of a small tool.
CommandLine parsed(std::vector<std::string> args) {
  CommandLine cli(
      "tool", "a tool",
      {{"eps", "X", "radius"}, {"out", "FILE", "output"}, {"deterministic", "", "flag"}});
  args.insert(args.begin(), "tool");
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  EXPECT_TRUE(cli.parse(static_cast<int>(argv.size()), argv.data()));
  return cli;
}

TEST(CommandLine, ValuesFlagsAndDefaults) {
  const CommandLine cli = parsed({"--eps", "0.5", "--out=a.json", "--deterministic"});
  EXPECT_DOUBLE_EQ(cli.number("eps", 1.0), 0.5);
  EXPECT_EQ(cli.required("out"), "a.json");
  EXPECT_TRUE(cli.flag("deterministic"));
  EXPECT_DOUBLE_EQ(parsed({}).number("eps", 1.0), 1.0);
  EXPECT_FALSE(parsed({}).flag("deterministic"));
}

TEST(CommandLine, RosRemappingArgumentsAreSkipped) {
  const CommandLine cli =
      parsed({"--eps", "0.25", "__name:=rs_train", "__log:=/tmp/rs_train-1.log", "--out", "c"});
  EXPECT_DOUBLE_EQ(cli.number("eps", 1.0), 0.25);
  EXPECT_EQ(cli.required("out"), "c");
}

TEST(CommandLine, ErrorsNameTheOption) {
  auto message = [](std::vector<std::string> args) {
    try {
      parsed(std::move(args)).number("eps", 0);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message({"--epsilon", "1"})
                .find("unknown option --epsilon (options: --eps, --out, "
                      "--deterministic, --help)"),
            std::string::npos);
  EXPECT_NE(message({"--eps"}).find("--eps needs a value X"), std::string::npos);
  EXPECT_NE(message({"--eps", "abc"}).find("--eps"), std::string::npos);
  EXPECT_NE(message({"stray"}).find("unexpected argument 'stray'"), std::string::npos);
  EXPECT_NE(message({"--deterministic=1"}).find("takes no value"), std::string::npos);
}

}  // namespace
}  // namespace sa_rl
