#include "sa_rl/ros/process.h"

#include <ros/ros.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <random>

namespace sa_rl::ros_bridge {
namespace {

std::atomic<bool> g_standalone{false};
std::atomic<int> g_exit_code{0};

}  // namespace

uint64_t draw_process_epoch() {
  std::random_device device;
  const uint64_t noise =
      (static_cast<uint64_t>(device()) << 32) ^ device() ^
      static_cast<uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count()) ^
      (static_cast<uint64_t>(::getpid()) << 16);
  const uint64_t epoch = (noise ^ (noise >> 32)) & 0xffffffffu;
  return epoch == 0 ? 1 : epoch;
}

void set_standalone_process() { g_standalone = true; }
bool standalone_process() { return g_standalone; }

void request_exit(int code) {
  int expected = 0;
  g_exit_code.compare_exchange_strong(expected, code);
  // A nodelet ends its manager too: the run it belongs to cannot go on.
  ros::requestShutdown();
}

int requested_exit_code() { return g_exit_code; }

}  // namespace sa_rl::ros_bridge
