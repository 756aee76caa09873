#include "sa_rl/algorithms/replay_buffer.h"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "sa_rl/common/error.h"

namespace sa_rl::algorithms {

ReplayBuffer::ReplayBuffer(int64_t capacity, int observation_size, int action_size)
    : capacity_(capacity), obs_(observation_size), act_(action_size) {
  if (capacity < 1) throw InputError("replay capacity: expected an integer >= 1");
  if (observation_size < 1 || action_size < 1)
    throw InputError("replay buffer: observation and action sizes must be >= 1");
  const auto n = static_cast<size_t>(capacity);
  states_.resize(n * static_cast<size_t>(obs_));
  next_states_.resize(n * static_cast<size_t>(obs_));
  actions_.resize(n * static_cast<size_t>(act_));
  rewards_.resize(n);
  done_.resize(n);
}

void ReplayBuffer::add(const float* state, const float* action, float reward,
                       const float* next_state, bool done) {
  const auto slot = static_cast<size_t>(next_);
  std::copy(state, state + obs_, states_.begin() + slot * obs_);
  std::copy(next_state, next_state + obs_, next_states_.begin() + slot * obs_);
  std::copy(action, action + act_, actions_.begin() + slot * act_);
  rewards_[slot] = reward;
  done_[slot] = done ? 1 : 0;
  next_ = (next_ + 1) % capacity_;
  size_ = std::min(size_ + 1, capacity_);
  ++inserted_;
}

TransitionBatch ReplayBuffer::sample(int batch, Rng& rng) const {
  if (size_ == 0) throw std::logic_error("ReplayBuffer::sample: the buffer is empty");
  if (batch < 1) throw std::invalid_argument("ReplayBuffer::sample: batch must be >= 1");
  std::vector<int64_t> indices(static_cast<size_t>(batch));
  for (int64_t& i : indices)
    i = static_cast<int64_t>(rng.uniform_int(static_cast<uint64_t>(size_)));
  return gather(indices);
}

TransitionBatch ReplayBuffer::gather(const std::vector<int64_t>& indices) const {
  const auto rows = static_cast<Eigen::Index>(indices.size());
  TransitionBatch b;
  b.states.resize(rows, obs_);
  b.next_states.resize(rows, obs_);
  b.actions.resize(rows, act_);
  b.rewards.resize(rows, 1);
  b.done.resize(rows, 1);
  for (Eigen::Index r = 0; r < rows; ++r) {
    const int64_t i = indices[static_cast<size_t>(r)];
    if (i < 0 || i >= size_) throw std::out_of_range("ReplayBuffer::gather: slot out of range");
    const auto slot = static_cast<size_t>(i);
    std::copy_n(states_.begin() + slot * obs_, obs_, b.states.row(r).data());
    std::copy_n(next_states_.begin() + slot * obs_, obs_, b.next_states.row(r).data());
    std::copy_n(actions_.begin() + slot * act_, act_, b.actions.row(r).data());
    b.rewards(r, 0) = rewards_[slot];
    b.done(r, 0) = done_[slot];
  }
  b.indices = indices;
  return b;
}

size_t ReplayBuffer::storage_bytes() const {
  return (states_.size() + next_states_.size() + actions_.size() + rewards_.size()) *
             sizeof(float) +
         done_.size();
}

}  // namespace sa_rl::algorithms
