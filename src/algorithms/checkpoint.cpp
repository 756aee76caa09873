#include "sa_rl/algorithms/checkpoint.h"

#include <filesystem>

#include "sa_rl/common/atomic_file.h"
#include "sa_rl/common/error.h"

namespace sa_rl::algorithms {

Checkpoint read_checkpoint(const std::string& dir) {
  if (!std::filesystem::is_directory(dir))
    throw InputError(dir + ": not a directory (a learner checkpoint is a directory)");
  Checkpoint c;
  try {
    c.state = nlohmann::json::parse(read_file(dir + "/state.json"));
  } catch (const nlohmann::json::exception&) {
    throw InputError(dir + "/state.json: not valid JSON");
  }
  if (!c.state.is_object() || !c.state.contains("version") ||
      !c.state["version"].is_number_unsigned())
    throw InputError(dir + "/state.json: expected an unsigned integer 'version'");
  if (c.state.contains("env") && !c.state["env"].is_string())
    throw InputError(dir + "/state.json: expected 'env' to be a task name");
  if (c.state.contains("algorithm") && !c.state["algorithm"].is_string())
    throw InputError(dir + "/state.json: expected 'algorithm' to be a name");
  c.policy.version = c.state["version"].get<uint64_t>();
  c.policy.algorithm = c.state.value("algorithm", std::string("ppo"));
  c.env = c.state.value("env", std::string());
  c.policy.policy = nn::load_network_file(dir + "/policy.json");
  if (c.policy.policy.observation_filter) c.policy.policy.observation_filter->set_frozen(true);
  if (std::filesystem::exists(dir + "/value.json"))
    c.policy.value = nn::load_network_file(dir + "/value.json").network;
  return c;
}

}  // namespace sa_rl::algorithms
