#include <gtest/gtest.h>

#include <algorithm>
#include <stdexcept>
#include <tuple>

#include "sa_rl/common/rng.h"
#include "sa_rl/envs/start_ordered_episodes.h"

namespace sa_rl::envs {
namespace {

// Copies whose episodes have the given lengths, one after another, stepped in lock-step;
// returns the lock-step count at which `order` first reported complete() (-1: never).
struct Script {
  std::vector<std::vector<int>> lengths;  // per copy: its episodes' lengths
};

int run(const Script& s, StartOrderedEpisodes& order, int max_steps) {
  const int copies = static_cast<int>(s.lengths.size());
  std::vector<size_t> episode(copies, 0);
  std::vector<int> into(copies, 0);
  for (int t = 1; t <= max_steps; ++t) {
    for (int c = 0; c < copies; ++c) {
      const int length = s.lengths[c][episode[c] % s.lengths[c].size()];
      const bool ended = ++into[c] == length;
      // The return names the episode: copy * 1000 + its index in the copy.
      order.step(c, ended, {c, c * 1000.0 + static_cast<double>(episode[c]), length, true});
      if (ended) {
        into[c] = 0;
        ++episode[c];
      }
    }
    if (order.complete()) return t;
  }
  return -1;
}

TEST(StartOrderedEpisodes, OneCopyIsTheOrderOfFinishing) {
  StartOrderedEpisodes order(1, 3);
  EXPECT_EQ(run({{{2, 5, 1, 4}}}, order, 100), 8);
  const auto e = order.episodes();
  ASSERT_EQ(e.size(), 3u);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(e[k].episode_return, k);
  EXPECT_EQ(e[0].length, 2);
  EXPECT_EQ(e[1].length, 5);
  EXPECT_EQ(e[2].length, 1);
}

TEST(StartOrderedEpisodes, ShortEpisodesAreNotFavoured) {
  // Copy 0's episode lasts 10 steps, copy 1's 2 each. The first three finished are all copy 1's
  // (at steps 2, 4, 6); the first three started are copy 0's, copy 1's first and second.
  StartOrderedEpisodes order(2, 3);
  EXPECT_EQ(run({{{10}, {2}}}, order, 100), 10);
  const auto e = order.episodes();
  ASSERT_EQ(e.size(), 3u);
  EXPECT_EQ(e[0].env, 0);
  EXPECT_EQ(e[0].length, 10);
  EXPECT_EQ(e[1].episode_return, 1000.0);
  EXPECT_EQ(e[2].episode_return, 1001.0);
  // Five of copy 1's episodes finished before copy 0's one: all but the first two are dropped.
  EXPECT_EQ(order.finished(), 6);
}

TEST(StartOrderedEpisodes, TiesAtTheSameStepGoByCopy) {
  StartOrderedEpisodes order(3, 4);
  EXPECT_EQ(run({{{3}, {3}, {3}}}, order, 100), 6);
  const auto e = order.episodes();
  ASSERT_EQ(e.size(), 4u);
  EXPECT_EQ(e[0].episode_return, 0.0);
  EXPECT_EQ(e[1].episode_return, 1000.0);
  EXPECT_EQ(e[2].episode_return, 2000.0);
  EXPECT_EQ(e[3].episode_return, 1.0);  // copy 0's second: started at step 3 like the others
}

TEST(StartOrderedEpisodes, CompleteExactlyWhenTheFirstStartedHaveFinished) {
  // Against brute force: list every episode's (start, copy, end), take the `wanted` smallest
  // (start, copy); complete() must turn true at the step the last of them ends, no sooner.
  Rng rng(11);
  for (int trial = 0; trial < 300; ++trial) {
    const int copies = 1 + static_cast<int>(rng.uniform_int(6));
    const int wanted = 1 + static_cast<int>(rng.uniform_int(20));
    Script s;
    std::vector<std::tuple<int, int, int, double>> all;  // start, copy, end, return
    for (int c = 0; c < copies; ++c) {
      s.lengths.emplace_back();
      int start = 0;
      for (int k = 0; k < 60; ++k) {
        // Mixed lengths: mostly short falls, sometimes a full-length episode.
        const int length = rng.uniform() < 0.2 ? 50 : 1 + static_cast<int>(rng.uniform_int(8));
        s.lengths[c].push_back(length);
        all.emplace_back(start, c, start + length, c * 1000.0 + k);
        start += length;
      }
    }
    std::sort(all.begin(), all.end());
    int expected_end = 0;
    std::vector<double> expected_returns;
    for (int k = 0; k < wanted; ++k) {
      expected_end = std::max(expected_end, std::get<2>(all[k]));
      expected_returns.push_back(std::get<3>(all[k]));
    }
    StartOrderedEpisodes order(copies, wanted);
    ASSERT_EQ(run(s, order, 10000), expected_end) << "trial " << trial;
    std::vector<double> got;
    for (const auto& e : order.episodes()) got.push_back(e.episode_return);
    ASSERT_EQ(got, expected_returns) << "trial " << trial;
  }
}

TEST(StartOrderedEpisodes, BadArgumentsThrow) {
  EXPECT_THROW(StartOrderedEpisodes(0, 1), std::invalid_argument);
  EXPECT_THROW(StartOrderedEpisodes(1, 0), std::invalid_argument);
  StartOrderedEpisodes order(2, 1);
  EXPECT_THROW(order.step(2, false), std::out_of_range);
  EXPECT_THROW(order.step(-1, false), std::out_of_range);
  EXPECT_FALSE(order.complete());
  EXPECT_TRUE(order.episodes().empty());
}

}  // namespace
}  // namespace sa_rl::envs
