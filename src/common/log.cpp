#include "sa_rl/common/log.h"

#include <iostream>
#include <map>
#include <mutex>

namespace sa_rl {
namespace {

std::mutex& log_mutex() {
  static std::mutex m;
  return m;
}

LogSink& sink() {
  static LogSink s = [](LogLevel level, const std::string& message) {
    static const char* const kNames[] = {"info", "warning", "error"};
    std::cerr << "[sa_rl " << kNames[static_cast<int>(level)] << "] " << message << std::endl;
  };
  return s;
}

}  // namespace

void set_log_sink(LogSink s) {
  std::lock_guard<std::mutex> lock(log_mutex());
  sink() = std::move(s);
}

void log_message(LogLevel level, const std::string& message) {
  std::lock_guard<std::mutex> lock(log_mutex());
  sink()(level, message);
}

long log_throttled(LogLevel level, const std::string& kind, const std::string& message) {
  static std::map<std::string, long> counts;
  long n;
  {
    std::lock_guard<std::mutex> lock(log_mutex());
    n = ++counts[kind];
  }
  long mark = 1;
  while (mark < n) mark *= 10;
  if (mark == n) {
    log_message(level, n == 1 ? message : message + " (" + std::to_string(n) + " times so far)");
  }
  return n;
}

}  // namespace sa_rl
