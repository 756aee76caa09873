#pragma once

// A policy version as the learner publishes it and the nodes, checkpoints and tools hold it, and
// its kind: what the policy network's output means, which decides how actors act with it, which
// attacks and certificates apply and how a checkpoint is read. The kind is the registry's
// (algorithms/trainer.h), stored in state.json and carried by PolicyParams.

#include <cstdint>
#include <optional>
#include <string>

#include "sa_rl/algorithms/exploration.h"
#include "sa_rl/nn/network_json.h"

namespace sa_rl::algorithms {

enum class PolicyKind {
  kGaussian,       // a Gaussian over continuous actions: mean network, log std, filter (PPO)
  kDeterministic,  // a deterministic actor over raw observations (DDPG)
  kQNetwork,       // a Q network acting greedily over discrete actions (DQN)
  // A Gaussian whose mean is a recurrent network of the observations so far (ppo_lstm): the
  // actors carry each env copy's LSTM state; the value is recurrent too.
  kRecurrentGaussian,
};
// "gaussian", "deterministic", "q_network", "recurrent_gaussian": the names state.json and
// PolicyParams carry.
const char* policy_kind_name(PolicyKind kind);
// Throws InputError naming `where` and the names that exist for an unknown one.
PolicyKind parse_policy_kind(const std::string& name, const std::string& where);

// How a learned adversary's action becomes the perturbation.
enum class AdversaryKind {
  // SA-RL's "optimal" adversary (ATLA's): one entry per state dimension, s + eps hardtanh(a).
  kState,
  // PA-AD's director: a direction in the victim's action space, turned into the perturbation by
  // PA-AD's actor (attacks/paad.h, the reference's sign and one FGSM step).
  kPolicy,
};
const char* adversary_kind_name(AdversaryKind kind);  // "sa_rl", "paad"
// Throws InputError naming `where` and the kinds that exist.
AdversaryKind parse_adversary_kind(const std::string& name, const std::string& where);

struct PolicySnapshot {
  uint64_t version = 0;
  std::string algorithm;
  PolicyKind kind = PolicyKind::kGaussian;
  // network (or recurrent: kRecurrentGaussian), log_std (empty: deterministic), filter, eps and
  // action scales
  nn::NetworkFile policy;
  std::optional<nn::Network> value;  // V(s), or Q(s, a) over [state, action] (DDPG)
  std::optional<nn::RecurrentNetwork> recurrent_value;  // kRecurrentGaussian's V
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
  // ATLA with LSTM policies (kind kRecurrentGaussian): the adversary's recurrent V.
  std::optional<nn::RecurrentNetwork> atla_adversary_recurrent_value;
  double atla_eps = 0.0;
  // What atla_adversary's action is: a perturbation per state entry (ATLA) or PA-AD's direction
  // in the agent's action space (PA-ATLA: pa_atla_ppo).
  AdversaryKind atla_adversary_kind = AdversaryKind::kState;
};

// The certificate of a policy of this kind: "kl" (the Gaussian's KL change), "action" (the
// deterministic actor's action change), "dqn" (the certified greedy action); "" where none is
// computed (recurrent policies: no sound bound of an LSTM step is implemented).
const char* certificate_kind(PolicyKind kind);

// Deterministic policies (DDPG, and DQN's greedy policy): no Gaussian head.
inline bool is_deterministic(const PolicySnapshot& s) {
  return s.kind == PolicyKind::kDeterministic || s.kind == PolicyKind::kQNetwork;
}
inline bool is_recurrent(const PolicySnapshot& s) {
  return s.kind == PolicyKind::kRecurrentGaussian;
}
// The policy network is a Q network acting greedily (the DQN family).
inline bool is_q_policy(const PolicySnapshot& s) { return s.kind == PolicyKind::kQNetwork; }

}  // namespace sa_rl::algorithms
