#include "sa_rl/algorithms/checkpoint.h"

#include <filesystem>

#include "sa_rl/common/atomic_file.h"
#include "sa_rl/common/error.h"

namespace sa_rl::algorithms {
namespace {

nlohmann::json parse_json_file(const std::string& path, const std::string& name) {
  try {
    return nlohmann::json::parse(read_file(path));
  } catch (const nlohmann::json::exception&) {
    throw InputError(name + ": not valid JSON");
  }
}

Checkpoint read_pinned(const PinnedDirectory& pinned, const std::string& dir) {
  Checkpoint c;
  c.state = parse_json_file(pinned.path("state.json"), dir + "/state.json");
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
  try {
    c.policy.policy = nn::load_network_file(pinned.path("policy.json"));
    if (c.policy.policy.observation_filter) c.policy.policy.observation_filter->set_frozen(true);
    if (pinned.exists("value.json"))
      c.policy.value = nn::load_network_file(pinned.path("value.json")).network;
  } catch (const InputError& e) {
    // Name the file by the directory the user gave, not by /proc/self/fd.
    std::string what = e.what();
    const std::string prefix = pinned.path("");
    if (what.rfind(prefix, 0) == 0) what = dir + "/" + what.substr(prefix.size());
    throw InputError(what);
  }
  if (pinned.exists("optimizer.json"))
    c.optimizer = parse_json_file(pinned.path("optimizer.json"), dir + "/optimizer.json");
  return c;
}

}  // namespace

Checkpoint read_checkpoint(const std::string& dir) {
  // A writer may swap the directory while we read: read again from the new one.
  for (int attempt = 0;; ++attempt) {
    if (!std::filesystem::is_directory(dir))
      throw InputError(dir + ": not a directory (a learner checkpoint is a directory)");
    const PinnedDirectory pinned(dir);
    try {
      return read_pinned(pinned, dir);
    } catch (const InputError&) {
      if (!pinned.replaced() || attempt >= 4) throw;
    }
  }
}

}  // namespace sa_rl::algorithms
