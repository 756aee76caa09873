// PolicyHistory: the adversary's victim is the version its caller acts with.
#include <gtest/gtest.h>

#include <chrono>
#include <future>
#include <thread>

#include "sa_rl/ros/policy_history.h"

namespace sa_rl::ros_bridge {
namespace {

using std::chrono::duration;
using Clock = std::chrono::steady_clock;

PolicySnapshot version(uint64_t v) {
  PolicySnapshot s;
  s.version = v;
  s.algorithm = "ppo";
  return s;
}

double seconds_since(Clock::time_point t) { return duration<double>(Clock::now() - t).count(); }

TEST(PolicyHistory, FindsEachKeptVersionAndForgetsTheOldest) {
  PolicyHistory h(3);
  EXPECT_EQ(h.find(7, 1, duration<double>(0)).policy, nullptr);
  for (uint64_t v = 1; v <= 4; ++v) h.add(7, version(v));
  EXPECT_EQ(h.size(), 3u);
  for (uint64_t v = 2; v <= 4; ++v) {
    const PolicyHistory::Lookup l = h.find(7, v, duration<double>(0));
    EXPECT_TRUE(l.exact);
    EXPECT_EQ(l.newest, v == 4);
    ASSERT_NE(l.policy, nullptr);
    EXPECT_EQ(l.policy->version, v);
  }
  // Version 1 is gone: older than the newest, so no wait (30 s would show), the newest instead.
  const Clock::time_point start = Clock::now();
  const PolicyHistory::Lookup old = h.find(7, 1, duration<double>(30));
  EXPECT_LT(seconds_since(start), 5.0);
  EXPECT_FALSE(old.exact);
  EXPECT_TRUE(old.newest);
  EXPECT_EQ(old.policy->version, 4u);
  // The same version again replaces its entry.
  h.add(7, version(4));
  EXPECT_EQ(h.size(), 3u);
  EXPECT_TRUE(h.find(7, 2, duration<double>(0)).exact);
}

TEST(PolicyHistory, WaitsForAVersionOnItsWay) {
  PolicyHistory h;
  h.add(7, version(1));
  auto pending = std::async(std::launch::async, [&] { return h.find(7, 2, duration<double>(30)); });
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(pending.wait_for(std::chrono::seconds(0)), std::future_status::timeout)
      << "answered before version 2 arrived";
  h.add(7, version(2));
  ASSERT_EQ(pending.wait_for(std::chrono::seconds(10)), std::future_status::ready);
  const PolicyHistory::Lookup l = pending.get();
  EXPECT_TRUE(l.exact);
  EXPECT_EQ(l.policy->version, 2u);
}

TEST(PolicyHistory, AWaitEndsWhenSomethingNewerArrivesOrItRunsOutOnce) {
  PolicyHistory h;
  h.add(7, version(1));
  // Version 3 arrives instead of 2: 2 will never come.
  auto pending = std::async(std::launch::async, [&] { return h.find(7, 2, duration<double>(30)); });
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  h.add(7, version(3));
  ASSERT_EQ(pending.wait_for(std::chrono::seconds(10)), std::future_status::ready);
  PolicyHistory::Lookup l = pending.get();
  EXPECT_FALSE(l.exact);
  EXPECT_EQ(l.policy->version, 3u);
  // Version 5 never comes: the newest after the wait, and the next call for it does not wait.
  Clock::time_point start = Clock::now();
  l = h.find(7, 5, duration<double>(0.3));
  EXPECT_GE(seconds_since(start), 0.3);
  EXPECT_FALSE(l.exact);
  EXPECT_EQ(l.policy->version, 3u);
  start = Clock::now();
  l = h.find(7, 5, duration<double>(30));
  EXPECT_LT(seconds_since(start), 5.0);
  EXPECT_EQ(l.policy->version, 3u);
  // Nothing received at all: waits, then nothing.
  PolicyHistory empty;
  start = Clock::now();
  EXPECT_EQ(empty.find(0, 0, duration<double>(0.2)).policy, nullptr);
  EXPECT_GE(seconds_since(start), 0.2);
}

TEST(PolicyHistory, ANewLearnerEpochIsWaitedForAndAnOldOneIsNot) {
  PolicyHistory h;
  h.add(7, version(10));
  h.add(7, version(11));
  // A restarted learner (epoch 8) resumes from an older checkpoint: lower versions, still ahead.
  auto pending = std::async(std::launch::async, [&] { return h.find(8, 9, duration<double>(30)); });
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  h.add(8, version(9));
  ASSERT_EQ(pending.wait_for(std::chrono::seconds(10)), std::future_status::ready);
  EXPECT_TRUE(pending.get().exact);
  // An actor still on epoch 7 gets its own version while it is kept, and no wait for one that is
  // not: epoch 7 is over.
  const PolicyHistory::Lookup kept = h.find(7, 11, duration<double>(0));
  EXPECT_TRUE(kept.exact);
  EXPECT_EQ(kept.policy->version, 11u);
  const Clock::time_point start = Clock::now();
  const PolicyHistory::Lookup gone = h.find(7, 12, duration<double>(30));
  EXPECT_LT(seconds_since(start), 5.0);
  EXPECT_FALSE(gone.exact);
  EXPECT_EQ(gone.policy->version, 9u);
}

}  // namespace
}  // namespace sa_rl::ros_bridge
