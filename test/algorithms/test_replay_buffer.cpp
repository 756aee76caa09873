#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "sa_rl/algorithms/replay_buffer.h"
#include "sa_rl/common/error.h"

namespace sa_rl::algorithms {
namespace {

// Transition k: state (k, -k), action k / 10, reward k, next state (k + 1, -k - 1), done k % 3.
void add_numbered(ReplayBuffer& b, int k) {
  const float s[2] = {float(k), float(-k)}, next[2] = {float(k + 1), float(-k - 1)};
  const float a[1] = {k / 10.0f};
  b.add(s, a, float(k), next, k % 3 == 0);
}

TEST(ReplayBuffer, KeepsTheNewestAfterWrappingAround) {
  ReplayBuffer b(5, 2, 1);
  for (int k = 0; k < 3; ++k) add_numbered(b, k);
  EXPECT_EQ(b.size(), 3);
  for (int k = 3; k < 8; ++k) add_numbered(b, k);
  EXPECT_EQ(b.size(), 5);
  EXPECT_EQ(b.inserted(), 8u);
  const TransitionBatch all = b.gather({0, 1, 2, 3, 4});
  // Slots 0-2 were overwritten by transitions 5-7; 3 and 4 still hold 3 and 4.
  const std::vector<int> expected = {5, 6, 7, 3, 4};
  for (int r = 0; r < 5; ++r) {
    const int k = expected[r];
    EXPECT_EQ(all.states(r, 0), k);
    EXPECT_EQ(all.states(r, 1), -k);
    EXPECT_FLOAT_EQ(all.actions(r, 0), k / 10.0f);
    EXPECT_EQ(all.rewards(r, 0), k);
    EXPECT_EQ(all.next_states(r, 0), k + 1);
    EXPECT_EQ(all.next_states(r, 1), -k - 1);
    EXPECT_EQ(all.done(r, 0), k % 3 == 0 ? 1.0f : 0.0f);
  }
  EXPECT_THROW(b.gather({5}), std::out_of_range);
}

TEST(ReplayBuffer, SamplesUniformly) {
  ReplayBuffer b(10, 2, 1);
  for (int k = 0; k < 25; ++k) add_numbered(b, k);  // wrapped twice: uniform over what is held
  Rng rng(3);
  std::vector<int> counts(10, 0);
  const int draws = 200000;
  for (int i = 0; i < draws / 64 + 1; ++i) {
    const TransitionBatch batch = b.sample(64, rng);
    ASSERT_EQ(batch.states.rows(), 64);
    for (int r = 0; r < 64; ++r) {
      const int k = static_cast<int>(batch.states(r, 0));
      ASSERT_GE(k, 15);  // only the newest ten
      ASSERT_LT(k, 25);
      ++counts[k - 15];
    }
  }
  const double n = (draws / 64 + 1) * 64.0, expected = n / 10;
  double chi2 = 0;
  for (int c : counts) chi2 += (c - expected) * (c - expected) / expected;
  EXPECT_LT(chi2, 27.9);  // chi-square, 9 degrees of freedom: p = 0.001
}

TEST(ReplayBuffer, StorageIsSizedToTheTaskUpFront) {
  // Hopper-v3 at the reference capacity: 11 + 11 state floats, 3 action floats, a reward and a
  // done byte per transition, about 105 MB.
  ReplayBuffer hopper(1000000, 11, 3);
  EXPECT_EQ(hopper.storage_bytes(), 1000000u * ((11 + 11 + 3 + 1) * 4 + 1));
  EXPECT_EQ(hopper.capacity(), 1000000);
  EXPECT_EQ(hopper.size(), 0);
  Rng rng(1);
  EXPECT_THROW(hopper.sample(1, rng), std::logic_error);
  EXPECT_THROW(ReplayBuffer(0, 11, 3), InputError);
  EXPECT_THROW(ReplayBuffer(10, 0, 3), InputError);
}

// What a checkpoint writes reads back as the same buffer (contents, positions, what comes next);
// a damaged file is refused naming it.
TEST(ReplayBuffer, SerializesForCheckpoints) {
  ReplayBuffer b(5, 2, 1);
  for (int k = 0; k < 7; ++k) add_numbered(b, k);
  const std::string data = b.serialize();
  ReplayBuffer back = ReplayBuffer::deserialize(data, 2, 1, "replay.bin");
  EXPECT_EQ(back.size(), 5);
  EXPECT_EQ(back.inserted(), 7u);
  const std::vector<int64_t> all = {0, 1, 2, 3, 4};
  EXPECT_EQ(back.gather(all).states, b.gather(all).states);
  EXPECT_EQ(back.gather(all).done, b.gather(all).done);
  add_numbered(b, 7);
  add_numbered(back, 7);  // both overwrite the same slot next
  EXPECT_EQ(back.gather(all).rewards, b.gather(all).rewards);
  ReplayBuffer partial(10, 2, 1);
  add_numbered(partial, 0);
  EXPECT_EQ(ReplayBuffer::deserialize(partial.serialize(), 2, 1, "r").size(), 1);
  auto error = [](const std::string& d, int obs) {
    try {
      ReplayBuffer::deserialize(d, obs, 1, "replay.bin");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(error(data.substr(0, data.size() - 1), 2), "replay.bin: truncated");
  EXPECT_EQ(error(data + "x", 2), "replay.bin: trailing bytes");
  EXPECT_EQ(error(data, 3),
            "replay.bin: transitions of 2 observations and 1 actions, expected 3 and 1");
  EXPECT_NE(error("garbage\n", 2).find("expected the header"), std::string::npos);
  std::string bad = data;
  bad.replace(0, bad.find('\n'), "sa_rl.replay 1 5 2 1 9 0 7");
  EXPECT_EQ(error(bad, 2), "replay.bin: inconsistent capacity, size and positions");
}

}  // namespace
}  // namespace sa_rl::algorithms
