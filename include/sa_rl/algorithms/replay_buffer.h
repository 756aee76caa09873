#pragma once

// The off-policy learner's experience: a ring of transitions (s, a, r, s', done) in float storage
// sized to the task when constructed (no growth, no per-insert allocation), overwriting the
// oldest once full, sampled uniformly with replacement. Prioritized sampling (DQN) builds on the
// same storage.

#include <cstdint>
#include <string>
#include <vector>

#include "sa_rl/common/rng.h"
#include "sa_rl/nn/tape.h"

namespace sa_rl::algorithms {

// A sampled minibatch, one transition per row.
struct TransitionBatch {
  nn::Matrix states, actions, rewards, next_states, done;  // rewards and done: batch x 1
  std::vector<int64_t> indices;                            // slots in the buffer
};

class ReplayBuffer {
 public:
  // Throws InputError unless capacity >= 1 and the sizes are >= 1.
  ReplayBuffer(int64_t capacity, int observation_size, int action_size);

  // Appends one transition (arrays of observation_size / action_size floats); `done` masks the
  // bootstrap of s'. Returns the slot written.
  int64_t add(const float* state, const float* action, float reward, const float* next_state,
              bool done);
  // `batch` transitions drawn uniformly with replacement from those stored. Throws
  // std::logic_error when empty.
  TransitionBatch sample(int batch, Rng& rng) const;
  // The given slots (each < size()).
  TransitionBatch gather(const std::vector<int64_t>& indices) const;

  int64_t size() const { return size_; }
  int64_t capacity() const { return capacity_; }
  uint64_t inserted() const { return inserted_; }  // ever added (size() saturates at capacity)
  int observation_size() const { return obs_; }
  int action_size() const { return act_; }
  // Bytes of the storage, allocated up front.
  size_t storage_bytes() const;

  // The buffer as a checkpoint holds it (docs/formats.md, "replay.bin"): a header line
  // "sa_rl.replay 1 capacity obs act size next inserted\n", then the held slots' states,
  // actions, rewards, next states (float32, little-endian) and done bytes.
  std::string serialize() const;
  // Throws InputError (prefixed with `name`) for a malformed or truncated text, or one whose
  // sizes differ from expected_obs / expected_act.
  static ReplayBuffer deserialize(const std::string& data, int expected_obs, int expected_act,
                                  const std::string& name);

 private:
  int64_t capacity_;
  int obs_, act_;
  std::vector<float> states_, actions_, rewards_, next_states_;
  std::vector<uint8_t> done_;
  int64_t next_ = 0, size_ = 0;
  uint64_t inserted_ = 0;
};

}  // namespace sa_rl::algorithms
