#pragma once

// Between the core's types and the package's messages. Everything arriving from the network is
// validated here; a malformed message becomes an InputError saying what is wrong, which the
// nodes count and log (throttled) instead of acting on it.

#include <optional>
#include <string>

#include "sa_rl/Certify.h"
#include "sa_rl/NetworkParams.h"
#include "sa_rl/ObservationFilterState.h"
#include "sa_rl/Perturb.h"
#include "sa_rl/PolicyParams.h"
#include "sa_rl/Rollout.h"
#include "sa_rl/TrainStats.h"
#include "sa_rl/algorithms/training_report.h"
#include "sa_rl/algorithms/checkpoint.h"
#include "sa_rl/algorithms/on_policy_iteration.h"
#include "sa_rl/algorithms/ppo.h"
#include "sa_rl/nn/network_json.h"

namespace sa_rl::ros_bridge {

// Caps on sizes taken from messages, checked before any product of them or any allocation.
constexpr uint32_t kMaxRolloutSteps = 1u << 16, kMaxRolloutEnvs = 1u << 12,
                   kMaxObservationSize = 1u << 16, kMaxActionSize = 1u << 12;
constexpr uint64_t kMaxRolloutValues = 1ull << 26;  // any one array of a Rollout
constexpr size_t kMaxArchitectureBytes = 1u << 20, kMaxGrants = 1u << 12;

NetworkParams to_msg(const nn::Network& network);
nn::Network network_from_msg(const NetworkParams& msg);
// Recurrent networks (a recurrent policy's mean and value): the recurrent architecture format.
NetworkParams to_msg(const nn::RecurrentNetwork& network);
nn::RecurrentNetwork recurrent_network_from_msg(const NetworkParams& msg);

ObservationFilterState to_msg(const nn::ObservationFilter& filter);
// The filter for observations of `size` dimensions (frozen).
nn::ObservationFilter filter_from_msg(const ObservationFilterState& msg, int size);

using algorithms::PolicySnapshot;

PolicyParams to_msg(const PolicySnapshot& snapshot);
// Checks sizes (log_std per action, filter per observation, value network input), finiteness.
PolicySnapshot snapshot_from_msg(const PolicyParams& msg);
// The on-policy grants of a PolicyParams (the share_* arrays), checked for equal lengths.
std::vector<algorithms::Grant> grants_from_msg(const PolicyParams& msg);
void set_grants(PolicyParams& msg, const std::vector<algorithms::Grant>& grants);

// The learner's reports: the core's TrainingReport and the TrainStats message, field for field.
TrainStats to_msg(const algorithms::TrainingReport& r);
algorithms::TrainingReport report_from_msg(const TrainStats& s);

// Empty if the rollout is well-formed (every array of the size its header says, finite values,
// consistent episode records); otherwise what is wrong, e.g. "rewards: 63 values, expected 64".
std::string rollout_problem(const Rollout& msg);

// Where a chunk comes from: the actor process and its chunk number, the policy that acted.
struct ChunkOrigin {
  uint32_t actor_id = 0;
  uint64_t actor_epoch = 0, sequence = 0, learner_epoch = 0, policy_version = 0;
};
Rollout to_msg(const algorithms::StepChunk& chunk, const ChunkOrigin& origin);

// Why a request is refused: a kind to count it under and what to tell the caller.
struct RequestProblem {
  std::string kind, reason;
};
// A batch of normalized observations as the Perturb and Certify requests carry them: sizes
// capped, the array of batch x observation_size values, all finite; `expected_size` (if > 0)
// is the policy's input size.
std::optional<RequestProblem> observation_batch_problem(uint32_t batch, uint32_t observation_size,
                                                        const std::vector<float>& observations,
                                                        int expected_size);
// The adversary's checks of a Perturb request (attack name, eps, the batch).
std::optional<RequestProblem> perturb_request_problem(const Perturb::Request& req,
                                                      int expected_size);
// The certifier's checks of a Certify request (kind, method, eps, the batch).
std::optional<RequestProblem> certify_request_problem(const Certify::Request& req,
                                                      int expected_size);
// Throws InputError with rollout_problem()'s reason for a malformed message.
algorithms::StepChunk chunk_from_msg(const Rollout& msg);

}  // namespace sa_rl::ros_bridge
