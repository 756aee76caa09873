#pragma once

// Reading a learner checkpoint directory (README "Checkpoints and file formats"), for the
// learner's resume and the evaluator.

#include <nlohmann/json.hpp>
#include <string>

#include "sa_rl/ros/conversions.h"

namespace sa_rl::ros_bridge {

struct Checkpoint {
  PolicySnapshot policy;  // version and algorithm from state.json; the filter frozen
  std::string env;        // the task it was trained on ("" if state.json does not say)
  nlohmann::json state;   // state.json as read
};

// Throws InputError naming the file and what is wrong. value.json is optional.
Checkpoint read_checkpoint(const std::string& dir);

}  // namespace sa_rl::ros_bridge
