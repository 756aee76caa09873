// rostest: ATLA (train.launch algo:=atla_ppo) through the real learner and actor.
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <map>
#include <mutex>
#include <nlohmann/json.hpp>

#include "sa_rl/PolicyParams.h"
#include "sa_rl/Rollout.h"
#include "sa_rl/TrainStats.h"
#include "sa_rl/algorithms/checkpoint.h"
#include "sa_rl/ros/conversions.h"
#include "wait_for_json.h"

namespace sa_rl::ros_bridge {
namespace {

TEST(TrainAtla, AgentAndAdversaryAlternateAndBothAreCheckpointed) {
  ros::NodeHandle nh, pnh("~");
  std::string out;
  int rounds = 6;
  pnh.getParam("out", out);
  pnh.getParam("rounds", rounds);
  // The run's name and the adversary's action size: ATLA's, a value per observation entry (4 on
  // the pendulum); PA-ATLA's director (train_pa_atla.test), a value per action entry (1).
  std::string algorithm = "atla_ppo", kind = "sa_rl";
  int adversary_actions = 4;
  pnh.getParam("algorithm", algorithm);
  pnh.getParam("adversary_actions", adversary_actions);
  pnh.getParam("adversary_kind", kind);
  bool recurrent = false;  // LSTM policies (train_atla_lstm.test)
  pnh.getParam("recurrent", recurrent);
  std::mutex m;
  std::map<uint64_t, std::string> role_of_version;
  std::map<uint64_t, std::vector<float>> adversary_of_version;  // its parameters
  std::map<uint64_t, std::string> role_of_iteration;
  std::map<uint64_t, uint64_t> steps_of_iteration;
  struct Seen {
    long rows = 0, perturbed = 0, wrong_shape = 0, wrong_reward = 0, changed = 0;
  };
  std::map<std::string, Seen> seen;  // per role
  std::vector<Rollout::ConstPtr> rollouts;
  ros::Subscriber ps =
      nh.subscribe<PolicyParams>("policy", 100, [&](const PolicyParams::ConstPtr& p) {
        const algorithms::PolicySnapshot s = snapshot_from_msg(*p);
        std::lock_guard<std::mutex> lock(m);
        role_of_version[p->version] = s.atla_role;
        if (s.atla_adversary)
          adversary_of_version[p->version] =
              s.atla_adversary->recurrent ? nn::recurrent_parameters(*s.atla_adversary->recurrent)
                                          : s.atla_adversary->network.parameters();
      });
  ros::Subscriber rs = nh.subscribe<Rollout>("rollouts", 1000, [&](const Rollout::ConstPtr& r) {
    std::lock_guard<std::mutex> lock(m);
    rollouts.push_back(r);
  });
  ros::Subscriber ts =
      nh.subscribe<TrainStats>("train_stats", 100, [&](const TrainStats::ConstPtr& s) {
        std::lock_guard<std::mutex> lock(m);
        role_of_iteration[s->iteration] = s->atla_role;
        steps_of_iteration[s->iteration] = s->env_steps;
      });
  const std::optional<nlohmann::json> final_state =
      sa_rl::test::wait_for_final_checkpoint(out, 2 * rounds, 220);
  ASSERT_TRUE(final_state) << "no final checkpoint in " << out;
  ros::WallDuration(0.5).sleep();
  std::lock_guard<std::mutex> lock(m);
  // Iteration k (from 1) trains the agent when odd: one agent then one adversary iteration.
  ASSERT_EQ(role_of_iteration.size(), static_cast<size_t>(2 * rounds));
  for (const auto& [k, role] : role_of_iteration) {
    EXPECT_EQ(role, k % 2 == 1 ? "agent" : "adversary") << "iteration " << k;
    EXPECT_EQ(steps_of_iteration[k], 1024 * k);
  }
  // Version v is trained in iteration v + 1.
  for (const auto& [v, role] : role_of_version) {
    if (v >= static_cast<uint64_t>(2 * rounds)) continue;  // the final version: nothing to train
    EXPECT_EQ(role, v % 2 == 0 ? "agent" : "adversary") << "version " << v;
  }
  // The adversary changes only in its own iterations.
  for (const auto& [v, params] : adversary_of_version) {
    if (v == 0 || !adversary_of_version.count(v - 1)) continue;
    const bool trained = role_of_version[v - 1] == "adversary";
    EXPECT_EQ(params != adversary_of_version[v - 1], trained) << "version " << v;
  }
  for (const Rollout::ConstPtr& r : rollouts) {
    const auto role = role_of_version.find(r->policy_version);
    if (role == role_of_version.end()) continue;
    Seen& s = seen[role->second];
    const algorithms::StepChunk c = chunk_from_msg(*r);
    const long rows = static_cast<long>(c.steps) * c.envs;
    s.rows += rows;
    const bool adversary = role->second == "adversary";
    if (c.observations.cols() != 4 || c.actions.cols() != (adversary ? adversary_actions : 1))
      ++s.wrong_shape;
    for (long i = 0; i < rows; ++i) {
      s.perturbed += c.perturbed[static_cast<size_t>(i)];
      // The pendulum pays 1 per step; the adversary is paid -1.
      if (c.rewards(i, 0) != (adversary ? -1.0f : 1.0f)) ++s.wrong_reward;
    }
  }
  ASSERT_GT(seen["agent"].rows, 0);
  ASSERT_GT(seen["adversary"].rows, 0);
  EXPECT_EQ(seen["agent"].perturbed, seen["agent"].rows) << "every agent step perturbed";
  EXPECT_EQ(seen["adversary"].perturbed, 0);
  for (const auto& [role, s] : seen) {
    EXPECT_EQ(s.wrong_shape, 0) << role;
    EXPECT_EQ(s.wrong_reward, 0) << role;
  }
  // Both policies in the checkpoint: the agent where every reader looks, the adversary beside it.
  const nlohmann::json& state = *final_state;
  EXPECT_EQ(state["algorithm"], algorithm);
  EXPECT_EQ(state["atla"]["adversary_kind"], kind);
  EXPECT_EQ(state["atla"]["agent_iterations_done"], rounds);
  EXPECT_EQ(state["atla"]["adversary_iterations_done"], rounds);
  const algorithms::Checkpoint agent = algorithms::read_checkpoint(out);
  EXPECT_EQ(agent.policy.policy.output_size(), 1);
  const algorithms::Checkpoint adversary = algorithms::read_checkpoint(out + "/adversary");
  EXPECT_EQ(adversary.policy.policy.input_size(), 4);
  EXPECT_EQ(adversary.policy.policy.output_size(), adversary_actions);
  // LSTM policies (atla_ppo_lstm, atla_sa_ppo_lstm): both recurrent, both of the one kind.
  EXPECT_EQ(is_recurrent(agent.policy), recurrent);
  EXPECT_EQ(is_recurrent(adversary.policy), recurrent);
  EXPECT_EQ(adversary.policy.policy.recurrent.has_value(), recurrent);
  ASSERT_TRUE(adversary_of_version.count(2 * rounds));
  EXPECT_EQ(recurrent ? nn::recurrent_parameters(*adversary.policy.policy.recurrent)
                      : adversary.policy.policy.network.parameters(),
            adversary_of_version[2 * rounds]);
}

}  // namespace
}  // namespace sa_rl::ros_bridge

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_train_atla");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
