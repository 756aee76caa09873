#include "sa_rl/algorithms/checkpoint.h"

#include <filesystem>

#include "sa_rl/algorithms/trainer.h"
#include "sa_rl/common/atomic_file.h"
#include "sa_rl/common/error.h"

namespace sa_rl::algorithms {
namespace {

nlohmann::json parse_json_text(const std::string& text, const std::string& name) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception&) {
    throw InputError(name + ": not valid JSON");
  }
}

}  // namespace

Checkpoint parse_checkpoint(const CheckpointTexts& files, const std::string& dir) {
  Checkpoint c;
  c.state = parse_json_text(files.state, dir + "/state.json");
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
  if (c.state.contains("policy_kind")) {
    if (!c.state["policy_kind"].is_string())
      throw InputError(dir + "/state.json: expected 'policy_kind' to be a name");
    c.policy.kind = parse_policy_kind(c.state["policy_kind"].get<std::string>(),
                                      dir + "/state.json: policy_kind");
  } else {
    c.policy.kind = policy_kind_of_trained(c.policy.algorithm, dir + "/state.json: algorithm");
  }
  c.policy.policy = nn::parse_network_file(files.policy, dir + "/policy.json");
  if (c.policy.policy.observation_filter) c.policy.policy.observation_filter->set_frozen(true);
  if (is_recurrent(c.policy) != c.policy.policy.recurrent.has_value())
    throw InputError(dir + "/policy.json: " +
                     (is_recurrent(c.policy) ? "a recurrent_gaussian policy needs a recurrent network"
                                             : std::string("a recurrent network for a ") +
                                                   policy_kind_name(c.policy.kind) + " policy"));
  if (files.value && is_recurrent(c.policy)) {
    nn::NetworkFile value = nn::parse_network_file(*files.value, dir + "/value.json");
    if (!value.recurrent || value.recurrent->input_size() != c.policy.policy.input_size() ||
        value.recurrent->output_size() != 1)
      throw InputError(dir + "/value.json: expected a recurrent V over the policy's inputs");
    c.policy.recurrent_value = std::move(*value.recurrent);
  } else if (files.value) {
    c.policy.value = nn::parse_network_file(*files.value, dir + "/value.json").network;
    const int obs = c.policy.policy.network.input_size();
    const int q_input = obs + c.policy.policy.network.output_size();
    if (c.policy.value->input_size() != obs && c.policy.value->input_size() != q_input)
      throw InputError(dir +
                       "/value.json: its input is neither the policy's (V) nor state + "
                       "action (Q)");
  }
  if (files.optimizer) c.optimizer = parse_json_text(*files.optimizer, dir + "/optimizer.json");
  return c;
}

Checkpoint read_checkpoint(const std::string& dir) {
  // A writer may swap the directory while we read: read again from the new one.
  for (int attempt = 0;; ++attempt) {
    if (!std::filesystem::is_directory(dir))
      throw InputError(dir + ": not a directory (a learner checkpoint is a directory)");
    const PinnedDirectory pinned(dir);
    CheckpointTexts files;
    try {
      auto read = [&](const char* name) {
        try {
          return read_file(pinned.path(name));
        } catch (const InputError&) {
          throw InputError(dir + "/" + name + ": cannot open file");
        }
      };
      files.state = read("state.json");
      files.policy = read("policy.json");
      if (pinned.exists("value.json")) files.value = read("value.json");
      if (pinned.exists("optimizer.json")) files.optimizer = read("optimizer.json");
    } catch (const InputError&) {
      if (!pinned.replaced() || attempt >= 4) throw;
      continue;
    }
    return parse_checkpoint(files, dir);
  }
}

}  // namespace sa_rl::algorithms
