#pragma once

// Command-line options for the package's tools: `--name value` and `--flag` (ROS remapping
// arguments such as `__name:=x`, which roslaunch appends, are skipped). Unknown options,
// missing values and bad numbers throw InputError naming the option and what it accepts.

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace sa_rl {

struct OptionSpec {
  std::string name;        // without the leading "--"
  std::string value_name;  // empty for a flag
  std::string help;
};

class CommandLine {
 public:
  CommandLine(std::string program, std::string summary, std::vector<OptionSpec> options);

  // Throws InputError; returns false if --help was given (usage already printed).
  bool parse(int argc, char** argv);

  bool flag(const std::string& name) const;
  std::optional<std::string> value(const std::string& name) const;
  std::string required(const std::string& name) const;
  double number(const std::string& name, double fallback) const;
  std::string usage() const;

 private:
  const OptionSpec& spec(const std::string& name) const;

  std::string program_, summary_;
  std::vector<OptionSpec> options_;
  std::map<std::string, std::string> values_;
};

// A tool's main: runs `body`, mapping InputError to "<tool>: error: ..." and exit code 2, other
// exceptions to "<tool>: internal error: ..." and exit code 1.
int run_tool_main(const char* tool, const std::function<int()>& body);

}  // namespace sa_rl
