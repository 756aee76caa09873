#pragma once

// Logging for the ROS-free core. By default messages go to stderr; a ROS node installs a sink
// that forwards them to rosconsole.

#include <functional>
#include <string>

namespace sa_rl {

enum class LogLevel { kInfo, kWarning, kError };
using LogSink = std::function<void(LogLevel, const std::string&)>;

void set_log_sink(LogSink sink);
void log_message(LogLevel level, const std::string& message);

// Logs the 1st, 10th, 100th, ... occurrence of `kind` (with its count), so a recurring problem
// is reported without flooding the log. Returns the number of occurrences so far.
long log_throttled(LogLevel level, const std::string& kind, const std::string& message);

}  // namespace sa_rl
