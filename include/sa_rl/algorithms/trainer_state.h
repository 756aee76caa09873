#pragma once

// A trainer's checkpoint as files (docs/formats.md, "Checkpoints"): the one writer and the one
// reader every algorithm's save and resume go through. A directory holds
//   state.json       the counters and settings (version, iteration, env_steps, env, algorithm,
//                    policy_kind, and what the trainer adds: the reward filter, the limiter...)
//   <stem>.json      networks (policy.json, value.json, target_policy.json, ...)
//   optimizer.json   {"<name>": {"steps": n, "m": [...], "v": [...]}, ...}: the Adam states
//   other files      replay.bin, priorities.bin, train_stats.csv (bytes as the trainer made them)
//   <part>/          a checkpoint of the same layout (ATLA's adversary/)
// Written as one unit (replace_directory_atomically): a reader never mixes two versions; entries
// the writer does not write (a recorder's bag, best/) are kept. No ROS.

#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "sa_rl/common/rng.h"
#include "sa_rl/nn/network_json.h"
#include "sa_rl/nn/optimizer.h"

namespace sa_rl::algorithms {

struct TrainerState {
  nlohmann::json state = nlohmann::json::object();  // state.json
  std::map<std::string, nn::NetworkFile> networks;  // by file stem
  std::map<std::string, nn::AdamState> optimizers;  // optimizer.json's entries
  std::map<std::string, std::string> files;         // other files, by name
  std::map<std::string, TrainerState> parts;        // subdirectories, by name

  // The network `stem`, the optimizer `name`, the file `name`, the part `name`: InputError
  // naming `where` (the directory) and the file if absent.
  const nn::NetworkFile& network(const std::string& stem) const;
  const nn::AdamState& optimizer(const std::string& name) const;
  const std::string& file(const std::string& name) const;
  const TrainerState& part(const std::string& name) const;
  // A state.json field of the given JSON type, or InputError naming it.
  uint64_t unsigned_field(const std::string& key) const;
  int64_t integer_field(const std::string& key) const;
  std::string string_field(const std::string& key) const;

  std::string where;  // the directory it was read from ("" when made in memory)
};

// Writes `s` to `dir` as one unit (creating dir's parents). Throws std::runtime_error on I/O
// failure, leaving dir as it was.
void write_trainer_state(const std::string& dir, const TrainerState& s);

// Reads from `dir` the entries `layout` names (its networks, optimizers, files and parts; its
// state and contents are ignored): what the trainer that wrote such a checkpoint holds. Files
// of `layout` that are absent are left out (the trainer says which it needs); a missing
// state.json, network or optimizer entry, or a malformed one, is an InputError naming the file.
// All from one version of the directory, even while a writer replaces it.
TrainerState read_trainer_state(const std::string& dir, const TrainerState& layout);

// optimizer.json's form of one Adam state, and back (InputError naming `where`).
nlohmann::json adam_state_json(const nn::AdamState& a);
nn::AdamState adam_state_from_json(const nlohmann::json& j, const std::string& where);
// Throws InputError naming `where` unless `s` fits `adam` (sizes, steps >= 0).
void check_fits(const nn::Adam& adam, const nn::AdamState& s, const std::string& where);

// Optimizers by their optimizer.json entry names.
using NamedOptimizers = std::vector<std::pair<std::string, nn::Adam*>>;
// Throws InputError naming the entry unless `s` holds a state for each optimizer that fits it.
// For callers that must check before they change something else and restore after.
void check_optimizers(const TrainerState& s, const NamedOptimizers& optimizers);
// Each optimizer's state from `s`, every one checked before any is restored: InputError naming
// the entry, changing nothing. Callers restore into copies of their learners.
void restore_optimizers(const TrainerState& s, const NamedOptimizers& optimizers);
// state.json's random stream `key` into `rng` (InputError naming the field, `rng` unchanged).
void restore_rng(const TrainerState& s, const std::string& key, Rng& rng);

}  // namespace sa_rl::algorithms
