#include "sa_rl/algorithms/replay_buffer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>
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

int64_t ReplayBuffer::add(const float* state, const float* action, float reward,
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
  return static_cast<int64_t>(slot);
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

namespace {

template <typename T>
void append(std::string& out, const std::vector<T>& v, size_t count) {
  out.append(reinterpret_cast<const char*>(v.data()), count * sizeof(T));
}

template <typename T>
void take(const std::string& data, size_t& at, std::vector<T>& v, size_t count,
          const std::string& name) {
  const size_t bytes = count * sizeof(T);
  if (data.size() - at < bytes) throw InputError(name + ": truncated");
  std::memcpy(v.data(), data.data() + at, bytes);
  at += bytes;
}

}  // namespace

std::string ReplayBuffer::serialize() const {
  std::string out = "sa_rl.replay 1 " + std::to_string(capacity_) + " " + std::to_string(obs_) +
                    " " + std::to_string(act_) + " " + std::to_string(size_) + " " +
                    std::to_string(next_) + " " + std::to_string(inserted_) + "\n";
  const auto n = static_cast<size_t>(size_);
  out.reserve(out.size() + n * ((2 * obs_ + act_ + 1) * sizeof(float) + 1));
  append(out, states_, n * obs_);
  append(out, actions_, n * act_);
  append(out, rewards_, n);
  append(out, next_states_, n * obs_);
  append(out, done_, n);
  return out;
}

ReplayBuffer ReplayBuffer::deserialize(const std::string& data, int expected_obs, int expected_act,
                                       const std::string& name) {
  const size_t eol = data.find('\n');
  if (eol == std::string::npos || eol > 256) throw InputError(name + ": no header line");
  std::istringstream header(data.substr(0, eol));
  std::string magic;
  int version = 0;
  int64_t capacity = 0, size = 0, next = 0;
  int obs = 0, act = 0;
  uint64_t inserted = 0;
  if (!(header >> magic >> version >> capacity >> obs >> act >> size >> next >> inserted) ||
      magic != "sa_rl.replay" || version != 1) {
    throw InputError(name +
                     ": expected the header 'sa_rl.replay 1 capacity obs act size next "
                     "inserted'");
  }
  if (obs != expected_obs || act != expected_act) {
    throw InputError(name + ": transitions of " + std::to_string(obs) + " observations and " +
                     std::to_string(act) + " actions, expected " + std::to_string(expected_obs) +
                     " and " + std::to_string(expected_act));
  }
  if (capacity < 1 || capacity > (int64_t(1) << 26) || size < 0 || size > capacity || next < 0 ||
      next >= capacity || inserted < static_cast<uint64_t>(size) ||
      (size < capacity && next != size)) {
    throw InputError(name + ": inconsistent capacity, size and positions");
  }
  ReplayBuffer b(capacity, obs, act);
  const auto n = static_cast<size_t>(size);
  size_t at = eol + 1;
  take(data, at, b.states_, n * obs, name);
  take(data, at, b.actions_, n * act, name);
  take(data, at, b.rewards_, n, name);
  take(data, at, b.next_states_, n * obs, name);
  take(data, at, b.done_, n, name);
  if (at != data.size()) throw InputError(name + ": trailing bytes");
  auto finite = [&](const std::vector<float>& v, size_t count) {
    for (size_t i = 0; i < count; ++i) {
      if (!std::isfinite(v[i])) throw InputError(name + ": non-finite value");
    }
  };
  finite(b.states_, n * obs);
  finite(b.actions_, n * act);
  finite(b.rewards_, n);
  finite(b.next_states_, n * obs);
  b.size_ = size;
  b.next_ = next;
  b.inserted_ = inserted;
  return b;
}

}  // namespace sa_rl::algorithms
