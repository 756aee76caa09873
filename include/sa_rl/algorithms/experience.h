#pragma once

// Experience as the actors collect it and the learners take it: chunks of consecutive steps of
// vectorized env copies, and the perturbation an adversary applies to what a policy sees. No ROS.

#include <cstdint>
#include <functional>
#include <vector>

#include "sa_rl/common/matrix.h"
#include "sa_rl/envs/vector_env.h"

namespace sa_rl::algorithms {

// T consecutive steps of N env copies as collected; row t * N + i is copy i at step t.
struct StepChunk {
  int steps = 0, envs = 0;
  Matrix raw_observations;  // as the env returned them
  Matrix observations;      // what the policy saw: normalized (and perturbed, if attacked)
  Matrix actions, log_probs, values, rewards, final_values;  // per row (x 1 but actions)
  std::vector<uint8_t> terminated, truncated;
  std::vector<uint8_t> perturbed;  // per row: 1 where the perturbation gave what the policy saw
  Matrix last_values;          // N x 1: V of the observation after the last step
  std::vector<envs::FinishedEpisode> finished;
  // Off-policy: per row the raw observation after the step (the episode's last one where it
  // ended); empty on-policy.
  Matrix next_raw_observations;
  // Per row, when recorded (evaluation bags, for rendering): the simulator state the row's raw
  // observation was taken in (MuJoCo: qpos, qvel); empty otherwise.
  MatrixD simulator_states;
  // Recurrent policies: each copy's LSTM state (h, c) before the chunk's first step, of the
  // policy's mean and of the value (copies x hidden): where the learner's sequences that
  // continue an episode start. Empty for feed-forward policies.
  Matrix policy_h, policy_c, value_h, value_c;
};

// Writes the copies' current simulator states into step t's rows of c.simulator_states (sized on
// step 0); a task without one (MinAtar) records nothing. Both collectors call it before stepping.
void record_simulator_states(const envs::VectorEnv& env, int t, StepChunk& c);

// The chunk's first `steps` steps (all its copies), as if collection had stopped there: its
// last_values become V of the observation after step `steps` - 1 (that step's successor's value,
// recorded in `values`), and `finished` keeps the episodes that ended within those steps. For
// an on-policy chunk that crosses its actor's grant (learner_coordinator.h). Throws
// std::invalid_argument unless 0 < steps < chunk.steps and the chunk has its on-policy rows.
StepChunk first_steps(StepChunk chunk, int steps);

// Maps the normalized observations the policy is about to see to the ones it will see (an
// adversary's nu); must keep the shape. It throws if it cannot answer: a step is never
// recorded as perturbed with the clean observation in its place.
using Perturbation = std::function<Matrix(const Matrix&)>;

}  // namespace sa_rl::algorithms
