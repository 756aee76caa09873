#pragma once

// Shared by the rostests that run a training or an evaluation through a launch file: a JSON file
// the nodes write (atomically, so whole once it exists), polled until it says what is awaited.

#include <ros/ros.h>

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "sa_rl/common/atomic_file.h"

namespace sa_rl::test {

// The file at `path` once it exists and `accept` takes it; nullopt after `seconds`.
inline std::optional<nlohmann::json> wait_for_json(
    const std::string& path, double seconds,
    const std::function<bool(const nlohmann::json&)>& accept = [](const nlohmann::json&) {
      return true;
    }) {
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(seconds);
  while (ros::WallTime::now() < deadline) {
    if (std::filesystem::exists(path)) {
      nlohmann::json j = nlohmann::json::parse(read_file(path));
      if (accept(j)) return j;
    }
    ros::WallDuration(0.2).sleep();
  }
  return std::nullopt;
}

// state.json of `out` once its iteration reaches `iterations`.
inline std::optional<nlohmann::json> wait_for_final_checkpoint(const std::string& out,
                                                               int iterations, double seconds) {
  return wait_for_json(out + "/state.json", seconds, [&](const nlohmann::json& s) {
    return s["iteration"].get<int>() >= iterations;
  });
}

// The evaluator's summary.json of `out`.
inline std::optional<nlohmann::json> wait_for_summary(const std::string& out, double seconds) {
  return wait_for_json(out + "/summary.json", seconds);
}

}  // namespace sa_rl::test
