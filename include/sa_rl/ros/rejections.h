#pragma once

// Counts rejected inputs (malformed messages, refused requests) by kind and logs each kind
// with throttling (1st, 10th, 100th, ... occurrence), so a node keeps working and says why.

#include <diagnostic_updater/DiagnosticStatusWrapper.h>

#include <map>
#include <mutex>
#include <string>

namespace sa_rl::ros_bridge {

class RejectionCounter {
 public:
  explicit RejectionCounter(std::string node) : node_(std::move(node)) {}
  void reject(const std::string& kind, const std::string& reason);
  std::map<std::string, long> counts() const;
  long total() const;
  // The node's summary (WARN with `problem` once anything was rejected, else OK) and one
  // "rejected.<kind>" value per kind.
  void report(diagnostic_updater::DiagnosticStatusWrapper& status,
              const std::string& problem) const;

 private:
  std::string node_;
  mutable std::mutex mutex_;
  std::map<std::string, long> counts_;
};

// Routes the core's log (sa_rl::log_message) to rosconsole.
void route_core_log_to_rosconsole();

}  // namespace sa_rl::ros_bridge
