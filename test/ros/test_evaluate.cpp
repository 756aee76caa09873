// rostest: evaluate.launch end to end (evaluator, actor, adversary, certifier on a checkpoint).
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <tuple>

#include "sa_rl/Certificate.h"
#include "sa_rl/PolicyParams.h"
#include "sa_rl/Rollout.h"
#include "sa_rl/common/atomic_file.h"
#include "sa_rl/ros/conversions.h"
#include "wait_for_json.h"

namespace sa_rl::ros_bridge {
namespace {

TEST(Evaluate, WritesTheSummaryAndABagOfTheAttackedRollouts) {
  ros::NodeHandle pnh("~");
  std::string out;
  int episodes = 0;
  double eps = 0;
  pnh.getParam("out", out);
  pnh.getParam("episodes", episodes);
  pnh.getParam("eps", eps);
  std::string checkpoint;
  pnh.getParam("checkpoint", checkpoint);
  const uint64_t version =
      nlohmann::json::parse(read_file(checkpoint + "/state.json"))["version"].get<uint64_t>();
  ASSERT_FALSE(out.empty());
  const std::optional<nlohmann::json> summary = test::wait_for_summary(out, 90);
  ASSERT_TRUE(summary) << "no " << out << "/summary.json";
  const nlohmann::json& s = *summary;
  EXPECT_EQ(s["env"], "InvertedPendulum-v2");
  EXPECT_EQ(s["attack"], "random");
  EXPECT_DOUBLE_EQ(s["eps"].get<double>(), eps);
  EXPECT_EQ(s["seed"], 3);
  EXPECT_EQ(s["policy_version"].get<uint64_t>(), version);
  ASSERT_EQ(s["returns"].size(), static_cast<size_t>(episodes));
  ASSERT_EQ(s["lengths"].size(), static_cast<size_t>(episodes));
  double sum = 0;
  for (double r : s["returns"]) sum += r;
  EXPECT_NEAR(s["mean"].get<double>(), sum / episodes, 1e-6);
  // The trained pendulum balances; one reward per step.
  for (size_t e = 0; e < s["returns"].size(); ++e)
    EXPECT_NEAR(s["returns"][e].get<double>(), s["lengths"][e].get<double>(), 1e-3);
  EXPECT_GT(s["mean"].get<double>(), 100.0);
  // Every observation moved, none beyond the budget.
  EXPECT_GT(s["perturbation_linf"]["mean"].get<double>(), 0.0);
  EXPECT_LE(s["perturbation_linf"]["max"].get<double>(), eps + 1e-6);
  ASSERT_TRUE(s["certificate"].is_object()) << s.dump();
  EXPECT_EQ(s["certificate"]["kind"], "kl");
  EXPECT_GT(s["certificate"]["mean"].get<double>(), 0.0);
  EXPECT_EQ(s["certificate"]["policy_version"].get<uint64_t>(), version);

  // The bag: the policy, the rollouts (true and perturbed observations), the certificate. The
  // summary's episodes are the first to start (step, then copy) of those rebuilt from the
  // rollouts' flags, not the first to finish.
  int copies = 0;
  pnh.getParam("envs", copies);
  EXPECT_EQ(s["env_copies"].get<int>(), copies);
  const std::string bag_path = s["bag"].get<std::string>();
  ASSERT_TRUE(std::filesystem::exists(bag_path));
  EXPECT_FALSE(std::filesystem::exists(bag_path + ".active"));
  rosbag::Bag bag(bag_path, rosbag::bagmode::Read);
  int policies = 0, certificates = 0;
  std::vector<std::tuple<long, int, double>> rebuilt;  // start step, copy, return
  std::vector<double> running(static_cast<size_t>(copies), 0.0);
  std::vector<long> started(static_cast<size_t>(copies), 0);
  long step = 0;
  double max_diff = 0;
  std::optional<PolicySnapshot> policy;
  for (const rosbag::MessageInstance& m : rosbag::View(bag)) {
    if (auto p = m.instantiate<PolicyParams>()) {
      ++policies;
      policy = snapshot_from_msg(*p);
    } else if (auto r = m.instantiate<Rollout>()) {
      ASSERT_TRUE(rollout_problem(*r).empty());
      ASSERT_TRUE(policy) << "the policy comes first";
      const algorithms::StepChunk c = chunk_from_msg(*r);
      const nn::Matrix clean = policy->policy.observation_filter->normalize(c.raw_observations);
      max_diff =
          std::max(max_diff, static_cast<double>((c.observations - clean).cwiseAbs().maxCoeff()));
      ASSERT_EQ(c.envs, copies);
      for (int t = 0; t < c.steps; ++t, ++step) {
        for (int k = 0; k < c.envs; ++k) {
          const size_t i = static_cast<size_t>(t * c.envs + k);
          running[k] += c.rewards(static_cast<Eigen::Index>(i), 0);
          if (c.terminated[i] || c.truncated[i]) {
            rebuilt.emplace_back(started[k], k, running[k]);
            running[k] = 0;
            started[k] = step + 1;
          }
        }
      }
    } else if (m.instantiate<Certificate>()) {
      ++certificates;
    }
  }
  EXPECT_EQ(policies, 1);
  EXPECT_EQ(certificates, 1);
  EXPECT_GT(max_diff, 0.0);
  EXPECT_LE(max_diff, eps + 1e-5);
  ASSERT_GE(rebuilt.size(), static_cast<size_t>(episodes));
  std::sort(rebuilt.begin(), rebuilt.end());
  for (int e = 0; e < episodes; ++e)
    EXPECT_NEAR(std::get<2>(rebuilt[static_cast<size_t>(e)]),
                s["returns"][static_cast<size_t>(e)].get<double>(), 1e-2)
        << "episode " << e;
}

}  // namespace
}  // namespace sa_rl::ros_bridge

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_evaluate");
  ros::AsyncSpinner spinner(1);
  spinner.start();
  return RUN_ALL_TESTS();
}
