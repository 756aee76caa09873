// rostest: a short PPO run through the real learner and actor nodes.
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <cmath>
#include <mutex>

#include "sa_rl/PolicyParams.h"
#include "sa_rl/Rollout.h"
#include "sa_rl/TrainStats.h"
#include "sa_rl/ros/conversions.h"

namespace sa_rl::ros_bridge {
namespace {

TEST(Train, PpoThroughTheGraphLearnsAndCountsStepsExactly) {
  ros::NodeHandle nh, pnh("~");
  int iterations = 20, steps = 1024;
  pnh.param("iterations", iterations, 20);
  pnh.param("steps_per_iteration", steps, 1024);
  std::mutex m;
  std::vector<TrainStats> stats;
  std::vector<uint64_t> versions;
  bool well_formed = true;
  ros::Subscriber s1 =
      nh.subscribe<TrainStats>("train_stats", 100, [&](const TrainStats::ConstPtr& msg) {
        std::lock_guard<std::mutex> lock(m);
        stats.push_back(*msg);
      });
  ros::Subscriber s2 =
      nh.subscribe<PolicyParams>("policy", 10, [&](const PolicyParams::ConstPtr& msg) {
        std::lock_guard<std::mutex> lock(m);
        versions.push_back(msg->version);
        try {
          snapshot_from_msg(*msg);
        } catch (const std::exception&) {
          well_formed = false;
        }
      });
  // Done when the last iteration's stats arrive (TrainStats is latched, so a test node that
  // connects late still sees it; it may miss earlier ones, which the checks allow).
  const ros::Time deadline = ros::Time::now() + ros::Duration(200);
  for (;;) {
    {
      std::lock_guard<std::mutex> lock(m);
      if (!stats.empty() && static_cast<int>(stats.back().iteration) >= iterations) break;
    }
    ASSERT_LT(ros::Time::now(), deadline) << "training did not finish in time";
    ros::Duration(0.1).sleep();
  }
  std::lock_guard<std::mutex> lock(m);
  EXPECT_TRUE(well_formed);
  ASSERT_GE(versions.size(), 1u);
  for (size_t i = 1; i < versions.size(); ++i)
    EXPECT_GT(versions[i], versions[i - 1]) << "versions must advance";
  EXPECT_GE(versions.back(), static_cast<uint64_t>(iterations));
  for (const TrainStats& st : stats) {
    EXPECT_EQ(st.env_steps, st.iteration * static_cast<uint64_t>(steps))
        << "exactly the configured steps";
  }
  // A random policy drops the pole within ~10 steps (mean return 7.7-8.5 in the first iteration
  // of every run seen); PPO must do much better by the end. NaN: no episode ended in the
  // iteration, i.e. the pole stayed up for the whole share.
  const double last = stats.back().mean_return;
  EXPECT_TRUE(!std::isfinite(last) || last > 50.0) << "final mean return " << last;
  if (stats.front().iteration == 1) {
    EXPECT_LT(stats.front().mean_return, 40.0);
  }
}

}  // namespace
}  // namespace sa_rl::ros_bridge

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_train");
  ros::AsyncSpinner spinner(1);
  spinner.start();
  return RUN_ALL_TESTS();
}
