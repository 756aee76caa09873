#include "sa_rl/envs/env.h"

#include "builtin_envs.h"
#include "sa_rl/common/error.h"

namespace sa_rl::envs {
namespace {

const std::vector<std::pair<std::string, EnvFactory>>& registry() {
  static const auto table = [] {
    auto tasks = mujoco_tasks();
    for (auto& task : minatar_tasks()) tasks.push_back(std::move(task));
    return tasks;
  }();
  return table;
}

}  // namespace

std::vector<std::string> registered_envs() {
  std::vector<std::string> names;
  for (const auto& entry : registry()) names.push_back(entry.first);
  return names;
}

std::unique_ptr<Env> make_env(const std::string& name, const EnvOptions& options) {
  for (const auto& entry : registry()) {
    if (entry.first == name) return entry.second(options);
  }
  std::string names;
  for (const auto& entry : registry()) names += (names.empty() ? "" : ", ") + entry.first;
  throw InputError("unknown environment '" + name + "' (environments: " + names + ")");
}

}  // namespace sa_rl::envs
