// rostest: adversary_train.launch trains the learned adversary of a fixed victim: SA-RL's
// (~kind sa_rl: a perturbation per observation dimension) or PA-AD's director (~kind paad: a
// direction per victim action dimension).
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <cmath>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>

#include "sa_rl/Rollout.h"
#include "sa_rl/TrainStats.h"
#include "sa_rl/common/atomic_file.h"
#include "sa_rl/nn/network_json.h"
#include "sa_rl/ros/conversions.h"
#include "wait_for_json.h"

namespace sa_rl::ros_bridge {
namespace {

TEST(AdversaryTrain, TheVictimsReturnFallsAsItsAdversaryLearns) {
  ros::NodeHandle nh, pnh("~");
  std::string out, victim, kind = "sa_rl";
  int iterations = 12;
  double eps = 0.3;
  pnh.getParam("out", out);
  pnh.getParam("iterations", iterations);
  pnh.getParam("eps", eps);
  pnh.getParam("victim", victim);
  pnh.getParam("kind", kind);
  // SA-RL's adversary acts per observation dimension (4), PA-AD's director per victim action (1).
  const int actions = kind == "paad" ? 1 : 4;
  std::mutex m;
  long steps = 0, bad_rewards = 0, bad_log_probs = 0, bad_shapes = 0;
  // The victim's mean return per iteration: -(the adversary's), from TrainStats.
  std::map<uint32_t, double> victim_return;
  ros::Subscriber rs = nh.subscribe<Rollout>("rollouts", 100, [&](const Rollout::ConstPtr& r) {
    const algorithms::StepChunk c = chunk_from_msg(*r);
    std::lock_guard<std::mutex> lock(m);
    const long rows = static_cast<long>(c.steps) * c.envs;
    steps += rows;
    if (c.actions.cols() != actions || c.observations.cols() != 4 || c.log_probs.rows() != rows)
      ++bad_shapes;
    for (long i = 0; i < rows; ++i) {
      // InvertedPendulum-v2 pays 1 per step: the adversary is paid -1.
      if (c.rewards(i, 0) != -1.0f) ++bad_rewards;
      if (!std::isfinite(c.log_probs(i, 0))) ++bad_log_probs;
    }
  });
  ros::Subscriber ts =
      nh.subscribe<TrainStats>("train_stats", 100, [&](const TrainStats::ConstPtr& s) {
        std::lock_guard<std::mutex> lock(m);
        if (s->episodes > 0) victim_return[s->iteration] = -s->mean_return;
      });
  const std::optional<nlohmann::json> final_state =
      sa_rl::test::wait_for_final_checkpoint(out, iterations, 220);
  ASSERT_TRUE(final_state) << "no final checkpoint in " << out;
  const nlohmann::json& s = *final_state;
  ASSERT_TRUE(s["adversary_of"].is_object()) << s.dump();
  EXPECT_EQ(s["adversary_of"]["victim"], victim);
  EXPECT_DOUBLE_EQ(s["adversary_of"]["eps"].get<double>(), eps);
  EXPECT_EQ(s["adversary_of"]["kind"], kind);
  EXPECT_EQ(s["algorithm"], "ppo");
  // The adversary's policy: its action per state, with its filter.
  const nn::NetworkFile adversary = nn::load_network_file(out + "/policy.json");
  EXPECT_EQ(adversary.network.input_size(), 4);
  EXPECT_EQ(adversary.network.output_size(), actions);
  EXPECT_TRUE(adversary.observation_filter.has_value());
  std::lock_guard<std::mutex> lock(m);
  EXPECT_GT(steps, 1024L * iterations / 2) << "rollouts seen";
  EXPECT_EQ(bad_shapes, 0);
  EXPECT_EQ(bad_rewards, 0);
  EXPECT_EQ(bad_log_probs, 0);
  ASSERT_GE(victim_return.size(), 4u) << "iterations with finished episodes";
  // The first iterations' adversary is a random one (std 1 before hardtanh); the last are trained.
  auto mean_of = [&](bool first) {
    double sum = 0;
    int n = 0;
    auto take = [&](const std::pair<const uint32_t, double>& e) {
      sum += e.second;
      ++n;
    };
    if (first) {
      auto it = victim_return.begin();
      for (int k = 0; k < 2 && it != victim_return.end(); ++k, ++it) take(*it);
    } else {
      auto it = victim_return.rbegin();
      for (int k = 0; k < 2 && it != victim_return.rend(); ++k, ++it) take(*it);
    }
    return sum / n;
  };
  const double early = mean_of(true), late = mean_of(false);
  if (kind == "paad") {
    // The pendulum has one action: a direction is only its sign, and PA-AD's actor (the
    // reference's: cosine plus norm, one FGSM step from a random start) has no gradient in the
    // cosine, so the director cannot steer it. Its perturbation is a full eps step along the
    // victim's sensitivity from the first iteration on: the victim (1000 unattacked) falls at once
    // and keeps falling.
    EXPECT_LT(std::max(early, late), 100.0)
        << "victim's return: first iterations " << early << ", last " << late;
  } else {
    EXPECT_LT(late, 0.6 * early) << "victim's return: first iterations " << early << ", last "
                                 << late;
  }
}

}  // namespace
}  // namespace sa_rl::ros_bridge

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_adversary_train");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
