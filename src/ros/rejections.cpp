#include "sa_rl/ros/rejections.h"

#include <ros/console.h>

#include "sa_rl/common/log.h"

namespace sa_rl::ros_bridge {

void RejectionCounter::reject(const std::string& kind, const std::string& reason) {
  long n;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    n = ++counts_[kind];
  }
  long mark = 1;
  while (mark < n) mark *= 10;
  if (mark == n)
    ROS_WARN("%s: rejected %s (%ld so far): %s", node_.c_str(), kind.c_str(), n, reason.c_str());
}

std::map<std::string, long> RejectionCounter::counts() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return counts_;
}

long RejectionCounter::total() const {
  long t = 0;
  for (const auto& [kind, n] : counts()) t += n;
  return t;
}

void RejectionCounter::report(diagnostic_updater::DiagnosticStatusWrapper& status,
                              const std::string& problem) const {
  const std::map<std::string, long> counts = this->counts();
  const bool any = !counts.empty();
  status.summary(
      any ? diagnostic_msgs::DiagnosticStatus::WARN : diagnostic_msgs::DiagnosticStatus::OK,
      any ? problem : std::string("ok"));
  for (const auto& [kind, n] : counts) status.add("rejected." + kind, n);
}

void route_core_log_to_rosconsole() {
  set_log_sink([](LogLevel level, const std::string& message) {
    switch (level) {
      case LogLevel::kInfo:
        ROS_INFO("%s", message.c_str());
        break;
      case LogLevel::kWarning:
        ROS_WARN("%s", message.c_str());
        break;
      case LogLevel::kError:
        ROS_ERROR("%s", message.c_str());
        break;
    }
  });
}

}  // namespace sa_rl::ros_bridge
