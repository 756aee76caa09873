#pragma once

// A node process the fault tests start, kill -9 and restart themselves (rostest's launch file
// cannot kill a node mid-test). Output goes to a log file under ~/.ros/log, for post-mortems.

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

namespace sa_rl::test {

class ChildProcess {
 public:
  ChildProcess(const std::vector<std::string>& argv, const std::string& log_name) {
    const char* home = std::getenv("HOME");
    log_ = std::string(home != nullptr ? home : "/tmp") + "/.ros/log/sa_rl_faults_" + log_name +
           ".log";
    // The log is appended to (earlier runs stay for post-mortems); output() is this process's.
    std::ifstream existing(log_, std::ios::ate | std::ios::binary);
    start_offset_ = existing ? static_cast<std::streamoff>(existing.tellg()) : 0;
    pid_ = ::fork();
    if (pid_ == 0) {
      const int fd = ::open(log_.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      if (fd >= 0) {
        ::dup2(fd, 1);
        ::dup2(fd, 2);
      }
      std::vector<char*> args;
      for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
      args.push_back(nullptr);
      ::execv(args[0], args.data());
      ::_exit(127);
    }
  }
  ~ChildProcess() {
    if (running()) kill(SIGKILL);
    wait(5.0);
  }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  void kill(int signal = SIGKILL) {
    if (pid_ > 0 && !reaped_) ::kill(pid_, signal);
  }
  bool running() {
    poll();
    return pid_ > 0 && !reaped_;
  }
  // The exit code once the process ended within `seconds` (128 + signal if killed), else -1.
  int wait(double seconds) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (running() && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    return reaped_ ? code_ : -1;
  }
  const std::string& log() const { return log_; }
  // Everything this process wrote to stdout and stderr so far (not an earlier run's: a test
  // once passed on a message that only an older build had written to the same log).
  std::string output() const {
    std::ifstream in(log_, std::ios::binary);
    in.seekg(start_offset_);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  }

 private:
  void poll() {
    if (pid_ <= 0 || reaped_) return;
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) {
      reaped_ = true;
      code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
  }

  pid_t pid_ = -1;
  bool reaped_ = false;
  int code_ = -1;
  std::string log_;
  std::streamoff start_offset_ = 0;
};

}  // namespace sa_rl::test
