// rostest: a short DQN (or SA-DQN) run on MinAtar Breakout through the real off-policy learner,
// actors and certifier: epsilon-greedy actors stream chunks under step credits, the learner
// samples by priority and updates 1:1 after learning starts, versions advance with a decaying
// epsilon, every version gets a certified action rate, the final checkpoint holds the Q
// networks, the replay buffer and the priorities.
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <cstdio>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>
#include <tuple>

#include "off_policy_run.h"
#include "sa_rl/algorithms/checkpoint.h"
#include "sa_rl/algorithms/prioritized_replay.h"
#include "sa_rl/common/atomic_file.h"
#include "sa_rl/ros/conversions.h"

namespace sa_rl::ros_bridge {
namespace {

TEST(TrainDqn, DiscreteOffPolicyThroughTheGraph) {
  ros::NodeHandle nh, pnh("~");
  bool expect_sa = false, final_eval_only = false;
  std::string checkpoint_dir;
  int total_steps = 0;
  pnh.param("expect_sa", expect_sa, false);
  pnh.param("final_eval_only", final_eval_only, false);
  pnh.param<std::string>("checkpoint_dir", checkpoint_dir, "");
  pnh.param("total_steps", total_steps, 0);
  std::filesystem::remove_all(checkpoint_dir);
  std::set<int> actions_seen;
  long non_index_actions = 0;
  test::OffPolicyRunRecorder run(nh, [&](const Rollout& msg) {
    for (float a : msg.actions) {
      if (a != static_cast<int>(a) || a < 0 || a > 2) ++non_index_actions;
      actions_seen.insert(static_cast<int>(a));
    }
  });
  ASSERT_TRUE(run.wait_until_finished(checkpoint_dir, total_steps, 200))
      << "training did not finish in time";
  ros::Duration(1.0).sleep();
  std::lock_guard<std::mutex> lock(run.m);
  const auto& [stats, policies, certificates] = std::tie(run.stats, run.policies, run.certificates);
  EXPECT_EQ(run.malformed, 0);
  EXPECT_EQ(non_index_actions, 0) << "Breakout-v1's actions are the indices 0, 1, 2";
  EXPECT_EQ(actions_seen, std::set<int>({0, 1, 2}));
  EXPECT_GE(run.streaming.size(), 1u) << "rollouts seen";
  ASSERT_EQ(run.actor_steps.size(), 2u) << "both actors reported";
  EXPECT_EQ(run.credited.size(), 2u) << "the learner granted steps to both actors";
  // Both streamed, in shares near even: credit goes round among actors holding none unused
  // (before, actor 0 took nearly every quantum: 4272 / 688 steps, or 64 for actor 1, seen).
  for (const auto& [id, steps] : run.actor_steps) {
    std::printf("actor %u: %lu steps\n", id, static_cast<unsigned long>(steps));
    EXPECT_GE(steps, static_cast<uint64_t>(total_steps) / 4)
        << "actor " << id << " took " << steps << " of " << total_steps << " steps";
  }
  for (size_t i = 1; i < policies.size(); ++i)
    EXPECT_GT(policies[i].version, policies[i - 1].version);
  ASSERT_GE(policies.size(), 10u);
  const PolicySnapshot last = snapshot_from_msg(policies.back());
  EXPECT_TRUE(is_q_policy(last));
  EXPECT_EQ(last.algorithm, expect_sa ? "sa_dqn_convex" : "dqn");
  EXPECT_EQ(last.policy.network.output_size(), 3);
  EXPECT_EQ(last.policy.network.input_size(), 400);
  EXPECT_TRUE(policies.front().warmup);
  EXPECT_FALSE(policies.back().warmup);
  // Epsilon: 1 until learning starts, then down to 0.1 by 3000 steps, then towards 0.
  EXPECT_DOUBLE_EQ(policies.front().epsilon, 1.0);
  for (size_t i = 1; i < policies.size(); ++i)
    EXPECT_LE(policies[i].epsilon, policies[i - 1].epsilon + 1e-12);
  EXPECT_LT(policies.back().epsilon, 0.1);
  const TrainStats& final = stats.back();
  const double after_start = static_cast<double>(final.env_steps) - 1000;
  EXPECT_NEAR(static_cast<double>(final.updates) / after_start, 1.0, 0.05);
  for (const TrainStats& st : stats) {
    EXPECT_LE(static_cast<double>(st.updates), static_cast<double>(st.env_steps) - 1000 + 1);
    EXPECT_EQ(st.replay_size, std::min<uint64_t>(st.env_steps, 20000));
    if (st.updates > 0) {
      EXPECT_GT(st.value_loss, 0.0) << "the TD loss";
    }
    if (expect_sa && st.env_steps > 2000) {
      EXPECT_GT(st.sa_eps, 0.0) << "at " << st.env_steps;
      EXPECT_LE(st.sa_eps, 0.05 + 1e-9);
      EXPECT_NE(st.sa_regularizer, 0.0);
    } else if (!expect_sa) {
      EXPECT_EQ(st.sa_regularizer, 0.0);
    }
  }
  for (const Certificate& c : certificates) {
    EXPECT_EQ(c.kind, "dqn");
    EXPECT_EQ(c.method, "ibp");
    EXPECT_GE(c.mean, 0.0) << "a certified action rate";
    EXPECT_LE(c.mean, 1.0);
  }
  const algorithms::Checkpoint cp = algorithms::read_checkpoint(checkpoint_dir);
  EXPECT_TRUE(is_q_policy(cp.policy));
  EXPECT_EQ(cp.state.at("env_steps").get<uint64_t>(), final.env_steps);
  EXPECT_TRUE(std::filesystem::exists(checkpoint_dir + "/target_policy.json"));
  // The priorities: every stored transition has one, some were updated away from the max.
  const algorithms::PrioritizedSampler p = algorithms::PrioritizedSampler::deserialize(
      read_file(checkpoint_dir + "/priorities.bin"), 20000, "priorities.bin");
  int set = 0, distinct_from_max = 0;
  for (int i = 0; i < 20000; ++i) {
    set += p.priority(i) > 0;
    distinct_from_max += p.priority(i) > 0 && p.priority(i) != p.max_priority();
  }
  EXPECT_EQ(set, static_cast<int>(final.env_steps));
  EXPECT_GT(distinct_from_max, 1000);
  const algorithms::Checkpoint best = algorithms::read_checkpoint(checkpoint_dir + "/best");
  EXPECT_TRUE(is_q_policy(best.policy));
  EXPECT_EQ(best.state.at("eval_returns").size(), 2u);
  if (final_eval_only) {
    // eval_every exceeds the run: no periodic evaluation ran, the model is the final policy.
    EXPECT_EQ(best.state.at("env_steps").get<uint64_t>(), final.env_steps);
  } else {
    EXPECT_LE(best.state.at("env_steps").get<uint64_t>(), final.env_steps);
  }
}

}  // namespace
}  // namespace sa_rl::ros_bridge

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_train_dqn");
  ros::AsyncSpinner spinner(1);
  spinner.start();
  return RUN_ALL_TESTS();
}
