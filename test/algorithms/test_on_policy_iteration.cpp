#include <gtest/gtest.h>

#include "sa_rl/algorithms/on_policy_iteration.h"

namespace sa_rl::algorithms {
namespace {

// `steps` steps of `envs` copies; every reward is `tag`, so tests can tell chunks apart.
StepChunk chunk(int steps, int envs, float tag = 1) {
  StepChunk c;
  c.steps = steps;
  c.envs = envs;
  const int rows = steps * envs;
  c.raw_observations = nn::Matrix::Zero(rows, 2);
  c.observations = nn::Matrix::Zero(rows, 2);
  c.actions = nn::Matrix::Zero(rows, 1);
  c.log_probs = nn::Matrix::Zero(rows, 1);
  c.values = nn::Matrix::Zero(rows, 1);
  c.rewards = nn::Matrix::Constant(rows, 1, tag);
  c.final_values = nn::Matrix::Zero(rows, 1);
  c.terminated.assign(rows, 0);
  c.truncated.assign(rows, 0);
  c.last_values = nn::Matrix::Zero(envs, 1);
  return c;
}

const StreamId kA{0, 11}, kB{1, 22}, kC{2, 33};

long total(const std::vector<std::pair<StreamId, long>>& shares) {
  long t = 0;
  for (const auto& s : shares) t += s.second;
  return t;
}

TEST(SplitSteps, EvenSharesInMultiplesOfEachActorsEnvs) {
  const auto shares = split_steps(1024, {{kA, 4}, {kB, 4}, {kC, 4}});
  ASSERT_EQ(shares.size(), 3u);
  EXPECT_EQ(total(shares), 1024);
  for (const auto& [stream, steps] : shares) {
    EXPECT_EQ(steps % 4, 0);
    EXPECT_GE(steps, 340);
    EXPECT_LE(steps, 344);
  }
  EXPECT_EQ(total(split_steps(1000, {{kA, 2}, {kB, 5}})), 1000);
  EXPECT_TRUE(split_steps(1024, {}).empty()) << "nobody to grant to";
  EXPECT_TRUE(split_steps(7, {{kA, 4}}).empty()) << "7 is no multiple of 4";
}

TEST(SequenceTracker, RejectsDuplicatesAndReplaysPerStream) {
  SequenceTracker t;
  EXPECT_TRUE(t.accept(kA, 0));
  EXPECT_TRUE(t.accept(kA, 1));
  EXPECT_FALSE(t.accept(kA, 1)) << "duplicate";
  EXPECT_FALSE(t.accept(kA, 0)) << "replay";
  EXPECT_TRUE(t.accept(kA, 5)) << "a gap is not a duplicate";
  EXPECT_TRUE(t.accept(kB, 0)) << "another process starts its own numbering";
  t.forget(kA);
  EXPECT_TRUE(t.accept(kA, 0));
}

TEST(OnPolicyIteration, TakesExactlyTheGrantedStepsFromEachActor) {
  OnPolicyIteration it(16);
  it.begin({{kA, 2}, {kB, 2}});
  EXPECT_EQ(it.granted(kA), 8);
  EXPECT_EQ(it.granted(kB), 8);
  EXPECT_EQ(it.add(kC, 0, chunk(2, 2)), OnPolicyIteration::Verdict::kNoGrant);
  EXPECT_EQ(it.add(kA, 0, chunk(2, 2)), OnPolicyIteration::Verdict::kAccepted);
  EXPECT_EQ(it.add(kA, 1, chunk(2, 2)), OnPolicyIteration::Verdict::kAccepted);
  EXPECT_EQ(it.add(kA, 2, chunk(1, 2)), OnPolicyIteration::Verdict::kOverGrant);
  EXPECT_FALSE(it.complete());
  EXPECT_EQ(it.add(kB, 0, chunk(4, 2)), OnPolicyIteration::Verdict::kAccepted);
  EXPECT_TRUE(it.complete());
  EXPECT_EQ(it.received(), 16);
}

// A rebalance (an actor joined) shrinks A's grant while A's next chunk is on its way: the chunk
// is taken up to the grant and the rest refused, so that A, which counts the chunk as sent, owes
// nothing the learner waits for (refused whole, the iteration stalled until the stall timeout:
// bench_capacity.py with 16 actors showed it).
TEST(OnPolicyIteration, AChunkCrossingAShrunkGrantIsTakenUpToTheGrant) {
  OnPolicyIteration it(24);
  it.begin({{kA, 2}});
  ASSERT_EQ(it.add(kA, 0, chunk(4, 2, 1)), OnPolicyIteration::Verdict::kAccepted);
  // B joins: of the 16 steps to come, A keeps 8 more (16 in all), B gets 8.
  ASSERT_TRUE(it.rebalance({{kA, 2}, {kB, 2}}));
  ASSERT_EQ(it.granted(kA), 16);
  long refused = -1;
  StepChunk late = chunk(6, 2, 3);  // A collected 12 more steps under its old grant
  for (int r = 0; r < 12; ++r) late.values(r, 0) = static_cast<float>(r);
  late.terminated[3] = 1;  // an episode ended at step 1 (copy 1)
  late.truncated[9] = 1;   // and one at step 4, beyond the grant
  late.finished = {{1, 5.0, 7, true}, {1, 6.0, 3, false}};
  EXPECT_EQ(it.add(kA, 1, late, &refused), OnPolicyIteration::Verdict::kTruncated);
  EXPECT_EQ(refused, 4);
  EXPECT_EQ(it.received(kA), 16);
  EXPECT_EQ(it.add(kA, 2, chunk(1, 2), &refused), OnPolicyIteration::Verdict::kOverGrant);
  EXPECT_EQ(refused, 2);
  // B stalls: A takes its steps, in a chunk that does not continue the truncated one.
  ASSERT_TRUE(it.revoke(kB, {{kA, 2}}));
  ASSERT_EQ(it.add(kA, 3, chunk(4, 2, 4)), OnPolicyIteration::Verdict::kAccepted);
  ASSERT_TRUE(it.complete()) << "no step owed by an actor that believes it delivered";
  const auto segments = it.take_segments();
  ASSERT_EQ(segments.size(), 2u);
  ASSERT_EQ(segments[0].stream, kA);
  ASSERT_EQ(segments[0].chunks.size(), 2u) << "chunks 0 and 1: one trajectory";
  EXPECT_EQ(segments[1].first_sequence, 3u) << "chunk 3 starts 2 steps after chunk 1's last kept";
  const StepChunk& kept = segments[0].chunks[1];
  EXPECT_EQ(kept.steps, 4);
  EXPECT_EQ(kept.rewards.rows(), 8);
  EXPECT_EQ(kept.terminated.size(), 8u);
  // Bootstrapped from step 4's values: V of the observation after the last kept step.
  EXPECT_FLOAT_EQ(kept.last_values(0, 0), 8.0f);
  EXPECT_FLOAT_EQ(kept.last_values(1, 0), 9.0f);
  ASSERT_EQ(kept.finished.size(), 1u) << "the episode that ended beyond the grant is not its";
  EXPECT_DOUBLE_EQ(kept.finished[0].episode_return, 5.0);
}

TEST(OnPolicyIteration, ADeadActorsStepsAreKeptAndItsRemainderGrantedToTheLive) {
  OnPolicyIteration it(16);
  it.begin({{kA, 2}, {kB, 2}});
  ASSERT_EQ(it.add(kA, 0, chunk(1, 2, 1)), OnPolicyIteration::Verdict::kAccepted);
  ASSERT_EQ(it.add(kB, 0, chunk(2, 2, 2)), OnPolicyIteration::Verdict::kAccepted);
  // B dies having delivered 4 of its 8 steps.
  EXPECT_TRUE(it.revoke(kB, {{kA, 2}}));
  EXPECT_EQ(it.granted(kB), 4);
  EXPECT_EQ(it.granted(kA), 12);
  EXPECT_EQ(it.unassigned(), 0);
  // The message's grants say the same: B's add up to what it delivered, A has a second one.
  long a = 0, b = 0;
  for (const Grant& g : it.grants()) (g.stream == kA ? a : b) += g.steps;
  EXPECT_EQ(a, 12);
  EXPECT_EQ(b, 4);
  EXPECT_EQ(it.grants().back().stream, kA);
  EXPECT_EQ(it.add(kB, 1, chunk(1, 2)), OnPolicyIteration::Verdict::kOverGrant)
      << "a late chunk of the dead actor beyond what it delivered";
  ASSERT_EQ(it.add(kA, 1, chunk(5, 2, 1)), OnPolicyIteration::Verdict::kAccepted);
  EXPECT_TRUE(it.complete());
  const auto segments = it.take_segments();
  ASSERT_EQ(segments.size(), 2u);
  EXPECT_EQ(segments[0].stream, kA);
  EXPECT_EQ(segments[0].chunks.size(), 2u) << "A's chunks 0 and 1 are one trajectory";
  EXPECT_EQ(segments[1].stream, kB);
  EXPECT_FLOAT_EQ(segments[1].chunks[0].rewards(0, 0), 2.0f) << "B's steps were kept";
}

TEST(OnPolicyIteration, WithNobodyLiveTheRemainderWaitsForTheNextActor) {
  OnPolicyIteration it(8);
  it.begin({{kA, 2}});
  ASSERT_EQ(it.add(kA, 0, chunk(1, 2)), OnPolicyIteration::Verdict::kAccepted);
  EXPECT_TRUE(it.revoke(kA, {})) << "its grant shrank, though nobody takes the rest";
  EXPECT_EQ(it.unassigned(), 6);
  const StreamId restarted{0, 99};  // same actor id, new process
  EXPECT_TRUE(it.grant_unassigned({{restarted, 2}}));
  EXPECT_EQ(it.granted(restarted), 6);
  ASSERT_EQ(it.add(restarted, 0, chunk(3, 2)), OnPolicyIteration::Verdict::kAccepted);
  EXPECT_TRUE(it.complete());
  // Two processes of actor 0: two streams, never one trajectory.
  const auto segments = it.take_segments();
  ASSERT_EQ(segments.size(), 2u);
  EXPECT_NE(segments[0].stream, segments[1].stream);
}

TEST(OnPolicyIteration, AGapInTheSequenceEndsASegment) {
  OnPolicyIteration it(12);
  it.begin({{kA, 1}});
  ASSERT_EQ(it.add(kA, 3, chunk(4, 1)), OnPolicyIteration::Verdict::kAccepted);
  ASSERT_EQ(it.add(kA, 5, chunk(4, 1)), OnPolicyIteration::Verdict::kAccepted);  // 4 was lost
  ASSERT_EQ(it.add(kA, 4, chunk(4, 1)), OnPolicyIteration::Verdict::kAccepted);  // ...came late
  auto segments = it.take_segments();
  ASSERT_EQ(segments.size(), 1u) << "sorted by sequence, 3-4-5 is consecutive";
  EXPECT_EQ(segments[0].first_sequence, 3u);

  it.begin({{kA, 1}});
  ASSERT_EQ(it.add(kA, 6, chunk(4, 1)), OnPolicyIteration::Verdict::kAccepted);
  ASSERT_EQ(it.add(kA, 8, chunk(8, 1)), OnPolicyIteration::Verdict::kAccepted);
  segments = it.take_segments();
  ASSERT_EQ(segments.size(), 2u);
  EXPECT_EQ(segments[0].first_sequence, 6u);
  EXPECT_EQ(segments[1].first_sequence, 8u);
}

TEST(OnPolicyIteration, AnActorThatJoinsGetsItsShareOfWhatIsStillToCome) {
  OnPolicyIteration it(16);
  it.begin({{kA, 2}});
  ASSERT_EQ(it.granted(kA), 16);
  EXPECT_TRUE(it.rebalance({{kA, 2}, {kB, 2}}));
  EXPECT_EQ(it.granted(kA), 8);
  EXPECT_EQ(it.granted(kB), 8);
  EXPECT_EQ(it.grants()[0].id, 1u) << "A's grant keeps its id and shrinks";
  EXPECT_EQ(it.grants()[0].steps, 8);
  EXPECT_FALSE(it.rebalance({{kA, 2}, {kB, 2}})) << "already balanced";
  // Later, with steps delivered: what is still to come is split, what arrived stays.
  ASSERT_EQ(it.add(kA, 0, chunk(2, 2)), OnPolicyIteration::Verdict::kAccepted);
  EXPECT_TRUE(it.rebalance({{kA, 2}, {kB, 2}, {kC, 2}}));
  EXPECT_EQ(it.granted(kA) + it.granted(kB) + it.granted(kC), 16);
  EXPECT_GE(it.granted(kC), 2);
  EXPECT_GE(it.granted(kA), it.received(kA));
  for (const Grant& g : it.grants()) EXPECT_EQ(g.steps % 2, 0);
  ASSERT_EQ(it.add(kC, 0, chunk(it.granted(kC) / 2, 2)), OnPolicyIteration::Verdict::kAccepted);
  ASSERT_EQ(it.add(kB, 0, chunk(it.granted(kB) / 2, 2)), OnPolicyIteration::Verdict::kAccepted);
  ASSERT_EQ(it.add(kA, 1, chunk((it.granted(kA) - 4) / 2, 2)),
            OnPolicyIteration::Verdict::kAccepted);
  EXPECT_TRUE(it.complete());
}

TEST(OnPolicyIteration, AStalledActorAloneIsGrantedItsRemainderAgain) {
  OnPolicyIteration it(8);
  it.begin({{kA, 2}});
  ASSERT_EQ(it.add(kA, 0, chunk(2, 2)), OnPolicyIteration::Verdict::kAccepted);
  // Its second chunk was lost: the learner grants the rest again, to the same process.
  EXPECT_TRUE(it.revoke(kA, {{kA, 2}}));
  EXPECT_EQ(it.granted(kA), 8);
  EXPECT_EQ(it.grants().size(), 2u);
  EXPECT_EQ(it.grants()[0].steps, 4) << "the first grant shrank to what arrived";
  EXPECT_EQ(it.grants()[1].steps, 4);
  EXPECT_EQ(it.streams_owing().size(), 1u);
}

TEST(RewardScalerStreams, ForgetRestartsOnlyThatGroupsReturns) {
  RewardScaler scaler(0.5);
  StepChunk a = chunk(1, 1, 1), b = chunk(1, 1, 1);
  scaler.apply(StreamId{0, 1}.group(), a);
  scaler.apply(StreamId{1, 1}.group(), b);
  scaler.forget(StreamId{0, 1}.group());
  const auto returns = scaler.state().returns;
  ASSERT_EQ(returns.size(), 1u);
  EXPECT_EQ(returns[0].first.first, (StreamId{1, 1}.group()));
  EXPECT_NE(StreamId({0, 1}).group(), (StreamId{0, 2}.group())) << "epochs tell processes apart";
}

}  // namespace
}  // namespace sa_rl::algorithms
