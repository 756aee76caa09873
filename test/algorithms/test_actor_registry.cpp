// The learner's live actors without a master: admission and replacement by a restarted
// process, death by silence, stalls, and silence excused while the learner could not listen.

#include <gtest/gtest.h>

#include "sa_rl/algorithms/actor_registry.h"
#include "sa_rl/common/error.h"

namespace sa_rl::algorithms {
namespace {

using std::chrono::milliseconds;
const ActorRegistry::Time t0{};

TEST(ActorRegistry, ARestartedActorReplacesItsPredecessorAndOthersStay) {
  ActorRegistry r(2.0, 5.0);
  r.admit({1, 10}, 4, t0);
  r.admit({2, 20}, 2, t0);
  EXPECT_TRUE(r.predecessors({1, 10}).empty());  // itself is no predecessor
  const std::vector<StreamId> replaced = r.predecessors({1, 11});
  ASSERT_EQ(replaced.size(), 1u);
  EXPECT_EQ(replaced[0], (StreamId{1, 10}));
  for (const StreamId& s : replaced) r.remove(s);
  r.admit({1, 11}, 4, t0);
  EXPECT_FALSE(r.known({1, 10}));
  EXPECT_TRUE(r.known({1, 11}));
  const LiveActors live = r.live();
  ASSERT_EQ(live.size(), 2u);
  EXPECT_EQ(live.at({2, 20}), 2);
  const StreamId except{2, 20};
  EXPECT_EQ(r.live(&except).size(), 1u);
}

TEST(ActorRegistry, ASilentActorIsDeadAfterTheTimeoutAndHeartbeatsKeepOthersAlive) {
  ActorRegistry r(2.0, 5.0);
  r.admit({1, 10}, 1, t0);
  r.admit({2, 20}, 1, t0);
  r.heard({2, 20}, t0 + milliseconds(1500));
  EXPECT_TRUE(r.dead(t0 + milliseconds(2000)).empty());  // not more than 2 s yet
  const auto dead = r.dead(t0 + milliseconds(2500));
  ASSERT_EQ(dead.size(), 1u);
  EXPECT_EQ(dead[0].first, (StreamId{1, 10}));
  EXPECT_DOUBLE_EQ(dead[0].second, 2.5);
  r.remove(dead[0].first);
  EXPECT_EQ(r.size(), 1u);
  r.heard({1, 10}, t0 + milliseconds(2600));  // a dead process's late heartbeat: not re-admitted
  EXPECT_FALSE(r.known({1, 10}));
}

TEST(ActorRegistry, OnlyLiveOwingActorsWithoutProgressStall) {
  ActorRegistry r(100.0, 5.0);
  r.admit({1, 10}, 1, t0);
  r.admit({2, 20}, 1, t0);
  r.progressed({2, 20}, t0 + milliseconds(4000));
  const std::vector<StreamId> owing = {{1, 10}, {2, 20}, {3, 30}};  // 3: not live
  const auto stalled = r.stalled(owing, t0 + milliseconds(6000));
  ASSERT_EQ(stalled.size(), 1u);
  EXPECT_EQ(stalled[0].first, (StreamId{1, 10}));
  EXPECT_DOUBLE_EQ(stalled[0].second, 6.0);
  r.all_progressed(t0 + milliseconds(6000));
  EXPECT_TRUE(r.stalled(owing, t0 + milliseconds(10000)).empty());
}

// A 3 s update with a 2 s timeout: the heartbeats that waited in the queue are not silence.
TEST(ActorRegistry, SilenceWhileTheLearnerWasDeafIsExcused) {
  ActorRegistry r(2.0, 5.0);
  r.admit({1, 10}, 1, t0);
  r.heard({1, 10}, t0 + milliseconds(1000));
  const auto deaf_from = t0 + milliseconds(1500), now = t0 + milliseconds(4500);
  r.excuse_silence_since(deaf_from, now);
  EXPECT_TRUE(r.dead(now + milliseconds(1000)).empty());  // 1.5 s of silence counted
  EXPECT_EQ(r.dead(now + milliseconds(2100)).size(), 1u);
  EXPECT_THROW(ActorRegistry(0.0, 1.0), InputError);
  EXPECT_THROW(ActorRegistry(1.0, -1.0), InputError);
}

}  // namespace
}  // namespace sa_rl::algorithms
