// rostest: a short DDPG (or SA-DDPG) run through the real off-policy learner, actors and
// certifier: the actors stream chunks under the learner's step credits, the learner updates at
// one update per env step after the warm-up, policy versions advance, every version is
// certified, the final checkpoint holds the networks and the replay buffer.
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <filesystem>
#include <mutex>
#include <tuple>

#include "off_policy_run.h"
#include "sa_rl/algorithms/checkpoint.h"
#include "sa_rl/ros/conversions.h"

namespace sa_rl::ros_bridge {
namespace {

TEST(TrainDdpg, OffPolicyThroughTheGraph) {
  ros::NodeHandle nh, pnh("~");
  int actors = 2;
  bool expect_sa = false;
  std::string checkpoint_dir;
  pnh.param("actors", actors, 2);
  pnh.param("expect_sa", expect_sa, false);
  pnh.param<std::string>("checkpoint_dir", checkpoint_dir, "");
  int total_steps = 0;
  pnh.param("total_steps", total_steps, 0);
  std::filesystem::remove_all(checkpoint_dir);
  test::OffPolicyRunRecorder run(nh);
  ASSERT_TRUE(run.wait_until_finished(checkpoint_dir, total_steps, 200))
      << "training did not finish in time";
  ros::Duration(1.0).sleep();  // a last report, if one is under way
  std::lock_guard<std::mutex> lock(run.m);
  const auto& [stats, policies, certificates] = std::tie(run.stats, run.policies, run.certificates);
  EXPECT_EQ(run.malformed, 0);
  EXPECT_EQ(static_cast<int>(run.streaming.size()), actors) << "every actor streamed";
  // Versions advance; the policy is deterministic with its exploration settings.
  for (size_t i = 1; i < policies.size(); ++i)
    EXPECT_GT(policies[i].version, policies[i - 1].version);
  ASSERT_GE(policies.size(), 10u);
  const PolicySnapshot last = snapshot_from_msg(policies.back());
  EXPECT_TRUE(is_deterministic(last));
  EXPECT_EQ(last.algorithm, expect_sa ? "sa_ddpg_convex" : "ddpg");
  EXPECT_TRUE(policies.front().warmup) << "the first version says: act at random";
  EXPECT_FALSE(policies.back().warmup);
  EXPECT_DOUBLE_EQ(policies.back().ou_sigma, 0.2);
  // The learner's reports: updates follow the env steps at 1:1 after the warm-up.
  const TrainStats& final = stats.back();
  EXPECT_LT(static_cast<int>(final.env_steps), total_steps + 16) << "one chunk past at most";
  const double after_warmup = static_cast<double>(final.env_steps) - 1000;
  EXPECT_NEAR(static_cast<double>(final.updates) / after_warmup, 1.0, 0.05);
  EXPECT_NEAR(final.update_ratio, 1.0, 0.05);
  for (const TrainStats& st : stats) {
    EXPECT_LE(static_cast<double>(st.updates), static_cast<double>(st.env_steps) - 1000 + 1);
    EXPECT_GT(st.updates_per_second, 0);
    EXPECT_EQ(st.replay_size, std::min<uint64_t>(st.env_steps, 1000000));
    if (expect_sa && st.env_steps > 1500) {
      EXPECT_GT(st.sa_regularizer, 0.0) << "at " << st.env_steps;
      EXPECT_GT(st.sa_eps, 0.0);
      EXPECT_LE(st.sa_eps, 0.3 + 1e-9);
    } else if (!expect_sa) {
      EXPECT_EQ(st.sa_regularizer, 0.0);
    }
  }
  // The actors stepped no more than their credit allowed (a chunk at most past it).
  EXPECT_LE(run.rollout_steps, static_cast<long>(final.env_steps) + 16 * actors);
  EXPECT_GE(run.max_credit, 16u);
  // Every certificate is the action kind's IBP bound, positive and at most the widest change
  // (tanh actions move within [-1, 1]: ||.||_2 <= 2).
  for (const Certificate& c : certificates) {
    EXPECT_EQ(c.kind, "action");
    EXPECT_EQ(c.method, "ibp");
    EXPECT_GT(c.action_l2, 0.0);
    EXPECT_LE(c.action_l2, 2.0 + 1e-6);
    EXPECT_LE(c.action_linf, c.action_l2 + 1e-9);
    EXPECT_LE(c.action_l2, c.action_l1 + 1e-9);
  }
  // The final checkpoint reads back: the networks, deterministic, and the whole buffer.
  const algorithms::Checkpoint cp = algorithms::read_checkpoint(checkpoint_dir);
  EXPECT_TRUE(is_deterministic(cp.policy));
  ASSERT_TRUE(cp.policy.value.has_value());
  EXPECT_EQ(cp.policy.value->input_size(), 5);
  EXPECT_EQ(cp.state.at("env_steps").get<uint64_t>(), final.env_steps);
  if (expect_sa) {
    EXPECT_EQ(cp.policy.policy.eps_scale.size(), 4u);
  }
  // Model selection: the best evaluated version, kept beside (for SA-DDPG only once eps reached
  // its target, 3000 steps here).
  const algorithms::Checkpoint best = algorithms::read_checkpoint(checkpoint_dir + "/best");
  EXPECT_TRUE(is_deterministic(best.policy));
  EXPECT_EQ(best.state.at("eval_returns").size(), 2u);
  EXPECT_DOUBLE_EQ(best.state.at("eval_mean").get<double>(),
                   cp.state.at("best_eval_mean").get<double>());
  if (expect_sa) {
    EXPECT_GE(best.state.at("env_steps").get<int>(), 3000);
  }
}

}  // namespace
}  // namespace sa_rl::ros_bridge

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_train_ddpg");
  ros::AsyncSpinner spinner(1);
  spinner.start();
  return RUN_ALL_TESTS();
}
