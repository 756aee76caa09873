#pragma once

// A learner checkpoint directory (README "Checkpoints and file formats"): read by the learner's
// resume, the evaluator and the tools, so that every reader checks the same things.

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "sa_rl/algorithms/exploration.h"
#include "sa_rl/nn/network_json.h"

namespace sa_rl::algorithms {

// A policy version as the learner publishes it and the nodes and tools hold it.
struct PolicySnapshot {
  uint64_t version = 0;
  std::string algorithm;
  nn::NetworkFile policy;  // network, log_std (empty: deterministic), filter, eps/action scales
  std::optional<nn::Network> value;  // V(s), or Q(s, a) over [state, action] (DDPG)
  // Off-policy actors: uniform random actions while warming up, otherwise OU noise (continuous)
  // or epsilon-greedy (discrete: the policy network is a Q network).
  bool warmup = false;
  OuOptions exploration;
  double epsilon = 0.0;
  // The adversarial-training baseline (discrete): this fraction of behaviour actions is greedy on
  // a PGD-perturbed observation (adv_steps steps at radius adv_eps, cross-entropy loss).
  double adv_ratio = 0.0, adv_eps = 0.0;
  int adv_steps = 10;
  // ATLA (algorithm atla_ppo, atla_sa_ppo): `policy` is the agent; atla_adversary its learned
  // adversary (a Gaussian over the agent's normalized observations, with its own filter) and
  // atla_adversary_value its value network; atla_role says which of the two this version trains
  // ("agent" or "adversary"; "" outside ATLA), atla_eps the adversary's budget.
  std::string atla_role;
  std::optional<nn::NetworkFile> atla_adversary;
  std::optional<nn::Network> atla_adversary_value;
  double atla_eps = 0.0;
};

// Deterministic policies (DDPG, and DQN's greedy policy): no Gaussian head.
inline bool is_deterministic(const PolicySnapshot& s) { return s.policy.log_std.empty(); }
// The policy network is a Q network acting greedily (the DQN family: dqn, adv_dqn, sa_dqn_*).
inline bool is_q_policy(const PolicySnapshot& s) {
  return s.algorithm.find("dqn") != std::string::npos;
}

struct Checkpoint {
  PolicySnapshot policy;     // version and algorithm from state.json; the filter frozen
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
