// rostest: the real certifier node, fed real PolicyParams and Rollout messages.
#include <diagnostic_msgs/DiagnosticArray.h>
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <mutex>

#include "sa_rl/Certificate.h"
#include "sa_rl/Certify.h"
#include "sa_rl/PolicyParams.h"
#include "sa_rl/Rollout.h"
#include "sa_rl/ros/certifier.h"
#include "signed.h"

namespace sa_rl::ros_bridge {
namespace {

PolicySnapshot policy(uint64_t version) {
  Rng rng(version);
  PolicySnapshot s;
  s.version = version;
  s.algorithm = "ppo";
  s.policy.network = nn::Network::mlp(3, {16}, 2, nn::Activation::kTanh, nn::Activation::kIdentity);
  s.policy.network.initialize_uniform(rng);
  s.policy.log_std = {-0.5f, -0.5f};
  s.policy.observation_filter = nn::ObservationFilter(3, 10.0);
  return s;
}

Rollout rollout(int steps) {
  Rollout r;
  r.steps = static_cast<uint32_t>(steps);
  r.envs = 1;
  r.observation_size = 3;
  r.action_size = 2;
  for (int i = 0; i < steps * 3; ++i)
    r.policy_observations.push_back(0.1f * static_cast<float>(i % 7) - 0.3f);
  r.observations = r.policy_observations;
  r.actions.assign(static_cast<size_t>(steps) * 2, 0.0f);
  r.rewards.assign(steps, 1.0f);
  r.terminated.assign(steps, 0);
  r.perturbed.assign(steps, 0);
  r.truncated.assign(steps, 0);
  r.log_probs.assign(steps, 0.0f);
  r.values.assign(steps, 0.0f);
  r.final_values.assign(steps, 0.0f);
  r.last_values.assign(1, 0.0f);
  return r;
}

class CertifierNodeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    policy_pub_ = nh_.advertise<PolicyParams>("policy", 1, true);
    rollout_pub_ = nh_.advertise<Rollout>("rollouts", 10, true);
    cert_sub_ =
        nh_.subscribe<Certificate>("certificate", 10, [this](const Certificate::ConstPtr& c) {
          std::lock_guard<std::mutex> lock(mutex_);
          certificates_.push_back(*c);
        });
  }
  std::optional<Certificate> wait_for_version(uint64_t version) {
    for (int i = 0; i < 200; ++i) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        for (const Certificate& c : certificates_) {
          if (c.policy_version == version) return c;
        }
      }
      ros::Duration(0.05).sleep();
    }
    return std::nullopt;
  }
  ros::NodeHandle nh_;
  ros::Publisher policy_pub_, rollout_pub_;
  ros::Subscriber cert_sub_;
  std::mutex mutex_;
  std::vector<Certificate> certificates_;
};

TEST_F(CertifierNodeTest, CertifiesEveryPolicyVersionOnRecentStates) {
  // Wait until the certifier is there (any start order), then feed it.
  ASSERT_TRUE(ros::service::waitForService("certify", ros::Duration(20)));
  rollout_pub_.publish(test::signed_msg(rollout(40), rollout_pub_.getTopic()));
  policy_pub_.publish(test::signed_msg(to_msg(policy(1)), policy_pub_.getTopic()));
  const std::optional<Certificate> c1 = wait_for_version(1);
  ASSERT_TRUE(c1.has_value()) << "no certificate for version 1";
  EXPECT_EQ(c1->kind, "kl");
  EXPECT_EQ(c1->method, "crown");
  EXPECT_DOUBLE_EQ(c1->eps, 0.05);
  EXPECT_EQ(c1->num_states, 40u);
  // The same numbers as the library on the same states.
  const Rollout r = rollout(40);
  const nn::Matrix states = Eigen::Map<const nn::Matrix>(r.policy_observations.data(), 40, 3);
  const CertificateResult expected =
      certify_states(policy(1), states, "kl", bounds::Method::kCrown, 0.05);
  EXPECT_NEAR(c1->mean, expected.mean, 1e-9);
  EXPECT_NEAR(c1->max, expected.max, 1e-9);
  EXPECT_GT(c1->mean, 0.0);
  // A new version gets its own certificate.
  policy_pub_.publish(test::signed_msg(to_msg(policy(2)), policy_pub_.getTopic()));
  EXPECT_TRUE(wait_for_version(2).has_value()) << "the policy version did not advance";
}

TEST_F(CertifierNodeTest, MalformedRolloutsAreCountedAndTheServiceAnswers) {
  ASSERT_TRUE(ros::service::waitForService("certify", ros::Duration(20)));
  policy_pub_.publish(test::signed_msg(to_msg(policy(3)), policy_pub_.getTopic()));
  Rollout bad = rollout(5);
  bad.rewards.pop_back();
  rollout_pub_.publish(test::signed_msg(bad, rollout_pub_.getTopic()));
  bool counted = false;
  ros::Subscriber diag = nh_.subscribe<diagnostic_msgs::DiagnosticArray>(
      "/diagnostics", 10, [&](const diagnostic_msgs::DiagnosticArray::ConstPtr& msg) {
        for (const auto& status : msg->status) {
          for (const auto& kv : status.values) counted = counted || kv.key == "rejected.rollout";
        }
      });
  for (int i = 0; i < 60 && !counted; ++i) ros::Duration(0.05).sleep();
  EXPECT_TRUE(counted);

  ros::ServiceClient client = nh_.serviceClient<Certify>("certify");
  Certify srv;
  srv.request.kind = "kl";
  srv.request.method = "ibp";
  srv.request.eps = 0.1;
  srv.request.batch = 4;
  srv.request.observation_size = 3;
  srv.request.observations.assign(12, 0.2f);
  bool answered = false;
  for (int i = 0; i < 60 && !answered; ++i) {  // until the certifier has version 3
    ASSERT_TRUE(test::signed_call(client, srv));
    answered = srv.response.ok && srv.response.certificate.policy_version == 3;
    ros::Duration(0.05).sleep();
  }
  ASSERT_TRUE(answered) << srv.response.error;
  EXPECT_EQ(srv.response.per_state.size(), 4u);
  EXPECT_EQ(srv.response.certificate.method, "ibp");
  srv.request.kind = "safety";
  ASSERT_TRUE(test::signed_call(client, srv));
  EXPECT_FALSE(srv.response.ok);
  EXPECT_EQ(srv.response.error, "kind: expected kl, action or dqn, got 'safety'");
  srv.request.kind = "kl";
  srv.request.observation_size = 4;
  srv.request.batch = 3;
  ASSERT_TRUE(test::signed_call(client, srv));
  EXPECT_FALSE(srv.response.ok);
  EXPECT_EQ(srv.response.error, "observation_size 4 does not match the policy's input size 3");
}

}  // namespace
}  // namespace sa_rl::ros_bridge

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_certifier_node");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
