#pragma once

// Runs one of the package's executables as a user would, capturing its output.

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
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

// A scratch directory for one test process: `name` made unique by the pid, absent at the start
// (not created: tools are expected to make it), removed with everything in it at the end.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& name)
      : path_(std::filesystem::temp_directory_path() /
              ("sa_rl_" + name + "_" + std::to_string(::getpid()))) {
    std::filesystem::remove_all(path_);
  }
  ~ScratchDir() { std::filesystem::remove_all(path_); }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

// A committed fixture under test/fixtures/ (SA_RL_SOURCE_DIR is set for every gtest).
inline std::string fixture(const std::string& name) {
  return std::string(SA_RL_SOURCE_DIR) + "/test/fixtures/" + name;
}

}  // namespace sa_rl::test
