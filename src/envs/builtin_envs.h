#pragma once

// The registry's tables: one line per task.

#include <utility>
#include <vector>

#include "sa_rl/envs/env.h"

namespace sa_rl::envs {

std::vector<std::pair<std::string, EnvFactory>> mujoco_tasks();
std::vector<std::pair<std::string, EnvFactory>> minatar_tasks();  // src/envs/minatar/

}  // namespace sa_rl::envs
