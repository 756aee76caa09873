#include "sa_rl/ros/local_service.h"

#include <map>
#include <mutex>

namespace sa_rl::ros_bridge::local_service_detail {
namespace {

// One table per process: it lives in sa_rl_ros, which the nodes and the nodelets link.
std::mutex& table_mutex() {
  static std::mutex m;
  return m;
}
std::map<std::string, std::shared_ptr<Entry>>& table() {
  static std::map<std::string, std::shared_ptr<Entry>> t;
  return t;
}

}  // namespace

void add(const std::string& name, const std::shared_ptr<Entry>& entry) {
  std::lock_guard<std::mutex> lock(table_mutex());
  table()[name] = entry;
}

void remove(const std::string& name, const Entry* entry) {
  std::lock_guard<std::mutex> lock(table_mutex());
  const auto it = table().find(name);
  if (it != table().end() && it->second.get() == entry) table().erase(it);
}

std::shared_ptr<Entry> find(const std::string& name) {
  std::lock_guard<std::mutex> lock(table_mutex());
  const auto it = table().find(name);
  return it == table().end() ? nullptr : it->second;
}

}  // namespace sa_rl::ros_bridge::local_service_detail
