// rostest: train.launch attack:=critic attack_ratio:=0.5, the adversarially trained baseline;
// with in_process:=true, actor 0's perturb calls reach the adversary nodelet directly.
#include <diagnostic_msgs/DiagnosticArray.h>
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <mutex>
#include <nlohmann/json.hpp>

#include "sa_rl/Rollout.h"
#include "sa_rl/common/atomic_file.h"
#include "sa_rl/ros/conversions.h"
#include "wait_for_json.h"

namespace sa_rl::ros_bridge {
namespace {

TEST(TrainAttacked, HalfOfTheStepsArePerturbedAndTheCheckpointSaysSo) {
  ros::NodeHandle nh, pnh("~");
  std::string out;
  int iterations = 4;
  double eps = 0.1, ratio = 0.5;
  pnh.getParam("out", out);
  pnh.getParam("iterations", iterations);
  pnh.getParam("eps", eps);
  pnh.getParam("ratio", ratio);
  bool local_calls = false;  // the adversary is a nodelet in the actor's manager
  pnh.getParam("local_calls", local_calls);
  std::mutex m;
  std::optional<std::pair<long, long>> calls;  // the actor's latest (perturb_calls, local ones)
  ros::Subscriber ds = nh.subscribe<diagnostic_msgs::DiagnosticArray>(
      "/diagnostics", 100, [&](const diagnostic_msgs::DiagnosticArray::ConstPtr& a) {
        for (const auto& status : a->status) {
          if (status.name.find("actor") == std::string::npos) continue;
          long all = -1, local = -1;
          for (const auto& kv : status.values) {
            if (kv.key == "perturb_calls") all = std::stol(kv.value);
            if (kv.key == "perturb_local_calls") local = std::stol(kv.value);
          }
          std::lock_guard<std::mutex> lock(m);
          if (all >= 0 && local >= 0) calls = std::make_pair(all, local);
        }
      });
  // Which steps were attacked is the actor's per-step draw (its exactness is the unit test's,
  // test_ppo's AttackRatio...); here: the share through the real graph, both kinds in chunks.
  long steps = 0, perturbed = 0, mixed_chunks = 0;
  ros::Subscriber rs = nh.subscribe<Rollout>("rollouts", 100, [&](const Rollout::ConstPtr& r) {
    const algorithms::StepChunk c = chunk_from_msg(*r);
    std::lock_guard<std::mutex> lock(m);
    long here = 0;
    for (int i = 0; i < c.steps * c.envs; ++i) here += c.perturbed[static_cast<size_t>(i)] ? 1 : 0;
    steps += c.steps * c.envs;
    perturbed += here;
    mixed_chunks += here > 0 && here < c.steps * c.envs ? 1 : 0;
  });
  const std::optional<nlohmann::json> final_state =
      sa_rl::test::wait_for_final_checkpoint(out, iterations, 150);
  ASSERT_TRUE(final_state) << "no final checkpoint in " << out;
  const nlohmann::json& s = *final_state;
  ASSERT_TRUE(s["training_attack"].is_object()) << s.dump();
  EXPECT_EQ(s["training_attack"]["attack"], "critic");
  EXPECT_DOUBLE_EQ(s["training_attack"]["eps"].get<double>(), eps);
  EXPECT_DOUBLE_EQ(s["training_attack"]["ratio"].get<double>(), ratio);
  EXPECT_EQ(s["algorithm"], "ppo");
  ros::WallDuration(2.5).sleep();  // the idle actor's next /diagnostics (1 Hz) has its last call
  std::lock_guard<std::mutex> lock(m);
  ASSERT_TRUE(calls) << "no actor status with perturb calls on /diagnostics";
  EXPECT_GT(calls->first, 0);
  EXPECT_EQ(calls->second, local_calls ? calls->first : 0)
      << calls->first << " perturb calls, " << calls->second << " of them direct";
  ASSERT_GT(steps, 1000) << "rollouts seen";
  const double share = static_cast<double>(perturbed) / static_cast<double>(steps);
  EXPECT_GT(share, ratio - 0.1) << perturbed << " of " << steps;
  EXPECT_LT(share, ratio + 0.1) << perturbed << " of " << steps;
  EXPECT_GT(mixed_chunks, 0);
}

}  // namespace
}  // namespace sa_rl::ros_bridge

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_train_attacked");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
