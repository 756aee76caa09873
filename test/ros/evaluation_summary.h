#pragma once

// Shared by the rostests of evaluate.launch: the evaluator's summary.json once it is written.

#include <ros/ros.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "sa_rl/common/atomic_file.h"

namespace sa_rl::test {

// summary.json of `out` (written atomically, so whole once it exists); nullopt after `seconds`.
inline std::optional<nlohmann::json> wait_for_summary(const std::string& out, double seconds) {
  const std::string path = out + "/summary.json";
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(seconds);
  while (ros::WallTime::now() < deadline) {
    if (std::filesystem::exists(path)) return nlohmann::json::parse(read_file(path));
    ros::WallDuration(0.2).sleep();
  }
  return std::nullopt;
}

}  // namespace sa_rl::test
