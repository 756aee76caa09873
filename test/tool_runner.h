#pragma once

// Runs one of the package's executables as a user would, capturing its output.

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace sa_rl::test {

struct ToolResult {
  int exit_code = -1;
  std::string out;
};

// `with_stderr`: capture stderr too (error messages); otherwise it is discarded.
inline ToolResult run_tool(const std::string& executable, const std::string& args,
                           bool with_stderr = true) {
  const std::string cmd = executable + " " + args + (with_stderr ? " 2>&1" : " 2>/dev/null");
  FILE* p = popen(cmd.c_str(), "r");
  ToolResult r;
  if (p == nullptr) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

}  // namespace sa_rl::test
