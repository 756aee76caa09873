#pragma once

// Shared by the rostests that run a whole training through a launch file: the checkpoint's
// state.json once the learner has written its last iteration.

#include <ros/ros.h>
#include <sys/stat.h>

#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "sa_rl/common/atomic_file.h"

namespace sa_rl::test {

// state.json of `out` once its iteration reaches `iterations`; nullopt after `seconds`.
inline std::optional<nlohmann::json> wait_for_final_checkpoint(const std::string& out,
                                                               int iterations, double seconds) {
  const std::string path = out + "/state.json";
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(seconds);
  while (ros::WallTime::now() < deadline) {
    struct stat st {};
    if (::stat(path.c_str(), &st) == 0) {
      const nlohmann::json s = nlohmann::json::parse(read_file(path));
      if (s["iteration"].get<int>() >= iterations) return s;
    }
    ros::WallDuration(0.2).sleep();
  }
  return std::nullopt;
}

}  // namespace sa_rl::test
