#pragma once

// The policy a learner checkpoint directory holds (docs/formats.md, "Checkpoints"), as the
// evaluator, the adversary, the certifier and the tools read it, so that every reader checks the
// same things. (The whole of a checkpoint, for resuming, is algorithms/trainer_state.h's.)

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "sa_rl/algorithms/policy.h"
#include "sa_rl/nn/network_json.h"

namespace sa_rl::algorithms {

struct Checkpoint {
  // Version, algorithm and kind from state.json (policy_kind; a checkpoint from before it
  // existed: the kind of the registered algorithm that trains its algorithm); the filter frozen.
  PolicySnapshot policy;
  std::string env;           // the task it was trained on ("" if state.json does not say)
  nlohmann::json state;      // state.json as read
  nlohmann::json optimizer;  // optimizer.json (null if absent)
};

// The files' texts, as read.
struct CheckpointTexts {
  std::string state, policy;
  std::optional<std::string> value, optimizer;
};
// Parses and checks them (what read_checkpoint does after reading); `dir` names the files.
Checkpoint parse_checkpoint(const CheckpointTexts& files, const std::string& dir);

// Every file from one version of the directory, even while the learner replaces it
// (replace_directory_atomically). Throws InputError naming the file and what is wrong.
// value.json and optimizer.json are optional.
Checkpoint read_checkpoint(const std::string& dir);

}  // namespace sa_rl::algorithms
