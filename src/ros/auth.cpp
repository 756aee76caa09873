#include "sa_rl/ros/auth.h"

#include <chrono>
#include <cctype>
#include <cstdlib>

#include "sa_rl/common/error.h"

namespace sa_rl::ros_bridge {

std::string default_auth_key_path(const std::string& master_uri, const std::string& ros_home) {
  // http://host:port/ -> host_port; anything but [A-Za-z0-9.-] becomes '_'.
  std::string name = master_uri;
  const size_t scheme = name.find("://");
  if (scheme != std::string::npos) name = name.substr(scheme + 3);
  while (!name.empty() && name.back() == '/') name.pop_back();
  for (char& c : name)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-')) c = '_';
  if (name.empty()) name = "default";
  return ros_home + "/sa_rl/keys/" + name + ".key";
}

GraphAuth::GraphAuth(const auth::Key& key, const std::string& sender)
    : key_(std::make_shared<auth::Key>(key)),
      verifier_(std::make_shared<auth::Verifier>(key)) {
  // The epoch is the start time, so a restarted sender is newer than its predecessor.
  const uint64_t epoch = static_cast<uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(
          std::chrono::system_clock::now().time_since_epoch())
          .count());
  signer_ = std::make_shared<auth::Signer>(key, sender, epoch);
}

GraphAuth GraphAuth::from_params(ros::NodeHandle& pnh) {
  bool on = true;
  std::string file;
  pnh.param("auth", on, true);
  pnh.param("auth_key_file", file, std::string());
  // A launch file's <param command="..."/> keeps the command's newline.
  while (!file.empty() && std::isspace(static_cast<unsigned char>(file.back()))) file.pop_back();
  const std::string node = pnh.getNamespace();
  if (!on) {
    ROS_WARN(
        "%s: ~auth = false: AUTHENTICATION IS OFF. This node signs nothing and accepts any "
        "message and call from anyone who can reach its ports (for debugging only)",
        node.c_str());
    return GraphAuth();
  }
  const bool given = !file.empty();
  if (!given) {
    const char* home = std::getenv("ROS_HOME");
    const char* user_home = std::getenv("HOME");
    const std::string ros_home =
        home && *home ? home : std::string(user_home && *user_home ? user_home : "/tmp") + "/.ros";
    file = default_auth_key_path(ros::master::getURI(), ros_home);
  }
  try {
    const auth::Key key = given ? auth::Key::load(file) : auth::Key::load_or_create(file);
    GraphAuth a(key, node);
    a.key_file_ = file;
    ROS_INFO("%s: ~auth = true, ~auth_key_file = %s%s", node.c_str(), file.c_str(),
             given ? "" : " (the graph's default)");
    return a;
  } catch (const InputError& e) {
    throw InputError(std::string("~auth_key_file: ") + e.what());
  }
}

void GraphAuth::report(diagnostic_updater::DiagnosticStatusWrapper& status) const {
  status.add("auth", enabled() ? "on" : "OFF (~auth = false: nothing is signed or checked)");
  if (!enabled())
    status.mergeSummary(diagnostic_msgs::DiagnosticStatus::WARN, "authentication is off");
}

std::string GraphAuth::response_channel(const std::string& service,
                                        const std::vector<uint8_t>& tag) {
  static const char* digits = "0123456789abcdef";
  std::string s = service + "/response:";
  for (uint8_t b : tag) {
    s += digits[b >> 4];
    s += digits[b & 15];
  }
  return s;
}

std::string GraphAuth::channel_kind(const std::string& channel) {
  // The last one or two components: "/ns/actor_status" -> actor_status,
  // "/perturb/request" -> perturb.request.
  std::string c = channel;
  std::string suffix;
  for (const char* part : {"/request", "/response"}) {
    const std::string p = part;
    if (c.size() > p.size() && c.compare(c.size() - p.size(), p.size(), p) == 0) {
      suffix = "." + p.substr(1);
      c.resize(c.size() - p.size());
    }
  }
  const size_t slash = c.rfind('/');
  return (slash == std::string::npos ? c : c.substr(slash + 1)) + suffix;
}

}  // namespace sa_rl::ros_bridge
