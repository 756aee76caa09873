// rostest: a DQN checkpoint evaluated under the PGD attack through evaluate.launch: every step
// perturbed within the eps box and the [0, 1] cell range, the certified action rate in the
// summary, and render_episode drawing the attacked episode from the bag.
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "sa_rl/Rollout.h"
#include "sa_rl/common/atomic_file.h"
#include "sa_rl/common/image.h"
#include "sa_rl/ros/conversions.h"
#include "wait_for_json.h"

namespace sa_rl::ros_bridge {
namespace {

TEST(EvaluateDqn, PgdPerturbsEveryStepInsideTheClippedBoxAndTheEpisodeIsDrawn) {
  ros::NodeHandle pnh("~");
  std::string out;
  int episodes = 0;
  double eps = 0;
  pnh.getParam("out", out);
  pnh.getParam("episodes", episodes);
  pnh.getParam("eps", eps);
  const std::optional<nlohmann::json> summary = test::wait_for_summary(out, 90);
  ASSERT_TRUE(summary) << "no " << out << "/summary.json";
  const nlohmann::json& s = *summary;
  EXPECT_EQ(s["env"], "MinAtar/Breakout-v1");
  EXPECT_EQ(s["attack"], "pgd");
  EXPECT_EQ(s["algorithm"], "dqn");
  ASSERT_EQ(s["returns"].size(), static_cast<size_t>(episodes));
  EXPECT_EQ(s["perturb_failures"], 0);
  EXPECT_EQ(s["perturbed_steps"], s["env_steps"]) << "every step was attacked";
  EXPECT_GT(s["perturbation_linf"]["mean"].get<double>(), 0.5 * eps);
  EXPECT_LE(s["perturbation_linf"]["max"].get<double>(), eps + 1e-6);
  ASSERT_TRUE(s["certificate"].is_object()) << s.dump();
  EXPECT_EQ(s["certificate"]["kind"], "dqn");
  EXPECT_EQ(s["certificate"]["method"], "ibp");
  EXPECT_GE(s["certificate"]["rate"].get<double>(), 0.0);
  EXPECT_LE(s["certificate"]["rate"].get<double>(), 1.0);

  // The bag's perturbed observations stay in [0, 1] and within eps of the true cells.
  const std::string bag_path = s["bag"].get<std::string>();
  ASSERT_TRUE(std::filesystem::exists(bag_path));
  int steps_episode0 = 0;
  bool ended = false;
  {
    rosbag::Bag bag(bag_path, rosbag::bagmode::Read);
    for (const rosbag::MessageInstance& m : rosbag::View(bag, rosbag::TopicQuery("/rollouts"))) {
      const Rollout::ConstPtr r = m.instantiate<Rollout>();
      ASSERT_TRUE(r);
      const algorithms::StepChunk c = chunk_from_msg(*r);
      EXPECT_GE(c.observations.minCoeff(), 0.0f);
      EXPECT_LE(c.observations.maxCoeff(), 1.0f);
      EXPECT_LE((c.observations - c.raw_observations).cwiseAbs().maxCoeff(), eps + 1e-5);
      for (int t = 0; t < c.steps && !ended; ++t) {
        ++steps_episode0;
        const size_t row = static_cast<size_t>(t) * c.envs;
        ended = c.terminated[row] || c.truncated[row];
      }
    }
  }
  ASSERT_TRUE(ended);
  const std::string gif = out + "/episode0.gif", png = out + "/episode0.png";
  const std::string cmd = std::string(RENDER_EPISODE) + " --bag " + bag_path +
                          " --env MinAtar/Breakout-v1 --gif " + gif + " --png " + png +
                          " --cell 8 > " + out + "/render.log 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << read_file(out + "/render.log");
  int w = 0, h = 0;
  const auto frames = decode_gif_indices(read_file(gif), &w, &h);
  EXPECT_EQ(static_cast<int>(frames.size()), steps_episode0) << "one frame per step";
  EXPECT_EQ(w, 2 * 81 + 8) << "the true state and the agent's view side by side";
  EXPECT_EQ(h, 81);
  // Not blank: the paddle, ball and bricks give more than the background and grid indices.
  std::set<uint8_t> colors(frames.front().begin(), frames.front().end());
  EXPECT_GE(colors.size(), 4u);
  EXPECT_TRUE(std::filesystem::exists(png));
  // A bad request is refused with a message, not drawn.
  const std::string bad = std::string(RENDER_EPISODE) + " --bag " + bag_path +
                          " --env MinAtar/Breakout-v1 --gif " + gif + " --episode 999 > " + out +
                          "/render_bad.log 2>&1";
  EXPECT_NE(std::system(bad.c_str()), 0);
  EXPECT_NE(read_file(out + "/render_bad.log").find("no episode 999"), std::string::npos);
}

}  // namespace
}  // namespace sa_rl::ros_bridge

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_evaluate_dqn");
  return RUN_ALL_TESTS();
}
