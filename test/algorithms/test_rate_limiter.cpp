#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <map>
#include <mutex>
#include <thread>

#include "sa_rl/algorithms/rate_limiter.h"
#include "sa_rl/common/error.h"

namespace sa_rl::algorithms {
namespace {

TEST(RateLimiter, WaitsForTheWarmUpThenHoldsTheRatio) {
  RateLimiter limiter({2.0, 100, 10});
  EXPECT_FALSE(limiter.can_update());
  EXPECT_EQ(limiter.step_allowance(), 100 + 5);  // (0 updates + 10 slack) / 2 per step
  limiter.record_steps(99);
  EXPECT_FALSE(limiter.can_update());
  limiter.record_steps(1);
  // At the warm-up's last step: 2 updates for it, then no more until more steps come.
  EXPECT_TRUE(limiter.can_update());
  limiter.record_update();
  limiter.record_update();
  EXPECT_FALSE(limiter.can_update());
  limiter.record_steps(1);
  EXPECT_TRUE(limiter.can_update());
  EXPECT_THROW(RateLimiter({0.0, 1, 1}), InputError);
  EXPECT_THROW(RateLimiter({1.0, -1, 1}), InputError);
  EXPECT_THROW(RateLimiter({1.0, 1, 0}), InputError);
}

TEST(StepCredits, SharesTheAllowanceAndReclaimsWhatALeaverDidNotUse) {
  StepCredits credits;
  const StreamId a{1, 10}, b{2, 20};
  credits.join(a, 0, 8);
  credits.join(b, 100, 8);  // joined having stepped 100 already: its credit starts there
  EXPECT_TRUE(credits.distribute(64, 0, 32));
  // 64 steps in quanta of 8, evenly, none holding more than 32 unused.
  EXPECT_EQ(credits.credits()[0].second, 32);
  EXPECT_EQ(credits.credits()[1].second, 132);
  EXPECT_EQ(credits.outstanding(), 64);
  EXPECT_FALSE(credits.distribute(64, 0, 32));
  // a uses 16 (stepped and received); the allowance grows by 16: a gets them back.
  credits.stepped(a, 16);
  credits.received(a, 16);
  EXPECT_TRUE(credits.distribute(80, 16, 32));
  EXPECT_EQ(credits.credits()[0].second, 48);
  // b leaves: its 32 unused return, and go to a up to its cap.
  credits.leave(b);
  EXPECT_TRUE(credits.distribute(80, 16, 64));
  EXPECT_EQ(credits.credits()[0].second, 16 + 64);
  // Steps a says it took but that never arrived (a lost chunk) are not credit in flight.
  credits.stepped(a, 48);
  EXPECT_EQ(credits.outstanding(), 32);
}

// Actors that use their credit at once (fast env steps, as MinAtar's) all hold nothing unused
// whenever the allowance grows by a quantum: the quanta go round, not all to the first actor.
TEST(StepCredits, ActorsThatUseTheirCreditAtOnceShareItEvenly) {
  StepCredits credits;
  const StreamId ids[3] = {{0, 5}, {1, 7}, {2, 3}};
  std::map<StreamId, int64_t> used;
  for (const StreamId& id : ids) credits.join(id, 0, 16);
  int64_t allowance = 0, received = 0;
  for (int round = 0; round < 300; ++round) {
    allowance += 16;  // one update's worth at a time
    credits.distribute(allowance, received, 256);
    for (const auto& [id, credit] : credits.credits()) {
      const int64_t step = credit - used[id];
      used[id] = credit;
      credits.stepped(id, credit);
      credits.received(id, step);
      received += step;
    }
  }
  EXPECT_EQ(received, 300 * 16);
  for (const StreamId& id : ids) EXPECT_EQ(used[id], 100 * 16) << "actor " << id.actor;
}

// Two actors of different speeds and a learner, each on its own thread, as in the graph: the
// ratio of updates to env steps after the warm-up stays within 5% of 1:1 at every look, and
// neither side can run away.
TEST(RateLimiter, HoldsTheRatioWithTwoAsynchronousActors) {
  const RateLimiterOptions options{1.0, 1000, 256};
  RateLimiter limiter(options);
  StepCredits credits;
  std::mutex mutex;
  const StreamId ids[2] = {{1, 1}, {2, 2}};
  const int64_t chunk = 16;
  for (const StreamId& id : ids) credits.join(id, 0, chunk);
  credits.distribute(limiter.step_allowance(), 0, options.slack);
  std::atomic<bool> stop{false};
  std::atomic<int64_t> worst_gap{0};
  auto actor = [&](int k, int spin) {
    int64_t stepped = 0;
    while (!stop) {
      bool allowed = false;
      {
        std::lock_guard<std::mutex> lock(mutex);
        for (const auto& [id, credit] : credits.credits()) {
          if (id == ids[k]) allowed = stepped + chunk <= credit;
        }
      }
      if (!allowed) {
        std::this_thread::yield();
        continue;
      }
      for (volatile int i = 0; i < spin; ++i) {
      }
      stepped += chunk;
      std::lock_guard<std::mutex> lock(mutex);
      credits.stepped(ids[k], stepped);
      credits.received(ids[k], chunk);
      limiter.record_steps(chunk);
      credits.distribute(limiter.step_allowance(), limiter.steps(), options.slack);
    }
  };
  std::thread fast(actor, 0, 2000), slow(actor, 1, 20000);
  int looks = 0;
  for (;;) {
    // An update costs more than a step of the fast actor: the actors wait for credit.
    for (volatile int i = 0; i < 3000; ++i) {
    }
    std::lock_guard<std::mutex> lock(mutex);
    if (limiter.updates() >= 40000) break;
    if (!limiter.can_update()) continue;
    limiter.record_update();
    credits.distribute(limiter.step_allowance(), limiter.steps(), options.slack);
    const int64_t after = limiter.steps() - options.min_steps;
    worst_gap = std::max<int64_t>(worst_gap, std::abs(after - limiter.updates()));
    if (after >= 10000 && limiter.updates() % 1000 == 0) {
      ++looks;
      EXPECT_NEAR(limiter.ratio(), 1.0, 0.05) << "after " << limiter.updates() << " updates";
    }
  }
  stop = true;
  fast.join();
  slow.join();
  EXPECT_GE(looks, 25);
  // The gap never exceeds the slack plus one chunk per actor.
  EXPECT_LE(worst_gap, options.slack + 2 * chunk);
}

}  // namespace
}  // namespace sa_rl::algorithms
