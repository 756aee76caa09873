#pragma once

// The registry's table: one line per task (src/envs/tasks.cpp).

#include <utility>
#include <vector>

#include "sa_rl/envs/env.h"

namespace sa_rl::envs {

std::vector<std::pair<std::string, EnvFactory>> mujoco_tasks();

}  // namespace sa_rl::envs
