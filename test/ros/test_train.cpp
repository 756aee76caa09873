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
  const ros::Time deadline = ros::Time::now() + ros::Duration(200);
  for (;;) {
    {
      std::lock_guard<std::mutex> lock(m);
      if (static_cast<int>(stats.size()) >= iterations) break;
    }
    ASSERT_LT(ros::Time::now(), deadline) << "training did not finish in time";
    ros::Duration(0.1).sleep();
  }
  std::lock_guard<std::mutex> lock(m);
  EXPECT_TRUE(well_formed);
  ASSERT_GE(versions.size(), 2u);
  for (size_t i = 1; i < versions.size(); ++i)
    EXPECT_GT(versions[i], versions[i - 1]) << "versions must advance";
  for (int i = 0; i < iterations; ++i) {
    EXPECT_EQ(stats[i].iteration, static_cast<uint64_t>(i + 1));
    EXPECT_EQ(stats[i].env_steps, static_cast<uint64_t>((i + 1) * steps))
        << "exactly the configured steps";
  }
  // A random policy drops the pole within a few dozen steps; PPO must do much better.
  const double first = stats.front().mean_return;
  double last = 0;
  for (int i = iterations - 3; i < iterations; ++i) {
    if (std::isfinite(stats[i].mean_return)) last = std::max(last, stats[i].mean_return);
    if (!std::isfinite(stats[i].mean_return))
      last = std::max(last, 1000.0);  // no episode ended: balanced all along
  }
  EXPECT_LT(first, 40.0);
  EXPECT_GT(last, 5 * first) << "first " << first << ", last " << last;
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
