// rostest: the real adversary node, called through its real service and topics.
#include <diagnostic_msgs/DiagnosticArray.h>
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <chrono>
#include <future>

#include "sa_rl/Perturb.h"
#include "sa_rl/PolicyParams.h"
#include "sa_rl/ros/conversions.h"
#include "signed.h"
#include "tool_runner.h"

namespace sa_rl::ros_bridge {
namespace {

Perturb make_request(const std::string& attack, double eps, uint32_t batch, uint32_t size) {
  Perturb srv;
  srv.request.attack = attack;
  srv.request.eps = eps;
  srv.request.batch = batch;
  srv.request.observation_size = size;
  for (uint32_t i = 0; i < batch * size; ++i)
    srv.request.observations.push_back(0.01f * static_cast<float>(i) - 1.0f);
  return srv;
}

class AdversaryNodeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(ros::service::waitForService("perturb", ros::Duration(20)))
        << "the adversary did not come up";
    client_ = nh_.serviceClient<Perturb>("perturb", true);
  }
  ros::NodeHandle nh_;
  ros::ServiceClient client_;
};

// The policy the tests after the first one attack (11 inputs); latched for the node's lifetime.
ros::Publisher& policy_publisher() {
  static ros::Publisher pub = ros::NodeHandle().advertise<PolicyParams>("policy", 1, true);
  return pub;
}

// First (tests run in order): before any policy, every attack but none is refused, since the
// ball's per-dimension scale and clip come from the policy. An evaluation's first steps were
// once attacked in an unscaled ball when its adversary got the latched policy after its actor.
TEST_F(AdversaryNodeTest, AttacksAreRefusedUntilAPolicyArrives) {
  Perturb early = make_request("random", 0.1, 2, 11);
  ASSERT_TRUE(test::signed_call(client_, early));
  EXPECT_FALSE(early.response.ok);
  EXPECT_NE(early.response.error.find("no policy received yet on "), std::string::npos)
      << early.response.error;
  EXPECT_TRUE(early.response.retry) << "a policy may still come";
  Perturb none = make_request("none", 0.1, 2, 11);
  ASSERT_TRUE(test::signed_call(client_, none));
  EXPECT_TRUE(none.response.ok) << none.response.error;
  EXPECT_EQ(none.response.observations, none.request.observations);

  PolicySnapshot s;
  s.version = 1;
  s.algorithm = "ppo";
  s.policy.network = nn::Network::mlp(11, {8}, 2, nn::Activation::kTanh, nn::Activation::kIdentity);
  s.policy.log_std = {0.0f, 0.0f};
  policy_publisher().publish(test::signed_msg(to_msg(s), policy_publisher().getTopic()));
  bool answered = false;
  for (int attempt = 0; attempt < 100 && !answered; ++attempt) {
    Perturb late = make_request("random", 0.1, 2, 11);
    ASSERT_TRUE(test::signed_call(client_, late));
    answered = late.response.ok;
    if (!answered) ros::Duration(0.1).sleep();
  }
  EXPECT_TRUE(answered) << "still refused 10 s after the policy was published";
}

TEST_F(AdversaryNodeTest, RandomStaysInTheBallAndNoneIsTheIdentity) {
  Perturb srv = make_request("random", 0.1, 16, 11);
  ASSERT_TRUE(test::signed_call(client_, srv));
  ASSERT_TRUE(srv.response.ok) << srv.response.error;
  ASSERT_EQ(srv.response.observations.size(), srv.request.observations.size());
  float max_change = 0;
  for (size_t i = 0; i < srv.request.observations.size(); ++i) {
    max_change =
        std::max(max_change, std::abs(srv.response.observations[i] - srv.request.observations[i]));
  }
  EXPECT_LE(max_change, 0.1f + 1e-6f);
  EXPECT_GT(max_change, 0.05f);
  Perturb none = make_request("none", 0.1, 4, 11);
  ASSERT_TRUE(test::signed_call(client_, none));
  EXPECT_EQ(none.response.observations, none.request.observations);
}

// A retried call (same actor and call number) gets the same draws, whatever came between;
// another call number or actor gets others.
TEST_F(AdversaryNodeTest, DrawsAreSeededByTheActorAndItsCallNumber) {
  auto answer = [&](uint32_t actor, uint64_t call) {
    Perturb srv = make_request("random", 0.1, 4, 11);
    srv.request.actor_id = actor;
    srv.request.call = call;
    EXPECT_TRUE(test::signed_call(client_, srv));
    EXPECT_TRUE(srv.response.ok) << srv.response.error;
    return srv.response.observations;
  };
  const std::vector<float> first = answer(1, 7);
  const std::vector<float> other_call = answer(1, 8);
  const std::vector<float> other_actor = answer(2, 7);
  EXPECT_EQ(answer(1, 7), first);
  EXPECT_NE(other_call, first);
  EXPECT_NE(other_actor, first);
  EXPECT_NE(other_actor, other_call);
}

TEST_F(AdversaryNodeTest, BadRequestsGetAnErrorAnswer) {
  Perturb unknown = make_request("fgsm", 0.1, 2, 3);
  ASSERT_TRUE(test::signed_call(client_, unknown));
  EXPECT_FALSE(unknown.response.ok);
  EXPECT_EQ(unknown.response.error,
            "unknown attack 'fgsm' (attacks: none, random, critic, mad, rs, rs_mad, pgd, optimal, paad)");
  Perturb negative = make_request("random", -1.0, 2, 3);
  ASSERT_TRUE(test::signed_call(client_, negative));
  EXPECT_FALSE(negative.response.ok);
  EXPECT_NE(negative.response.error.find("eps: expected a finite number >= 0"), std::string::npos);
  Perturb short_batch = make_request("random", 0.1, 2, 3);
  short_batch.request.observations.pop_back();
  ASSERT_TRUE(test::signed_call(client_, short_batch));
  EXPECT_FALSE(short_batch.response.ok);
  EXPECT_EQ(short_batch.response.error, "observations: 5 values for batch 2 x observation_size 3");
  // The Robust Sarsa attacks without a critic say how to train one.
  Perturb rs = make_request("rs", 0.1, 2, 11);
  ASSERT_TRUE(test::signed_call(client_, rs));
  EXPECT_FALSE(rs.response.ok);
  EXPECT_NE(rs.response.error.find("rs_train"), std::string::npos) << rs.response.error;
  // Each will be refused again: the caller is told not to retry.
  for (const Perturb* refused : {&unknown, &negative, &short_batch, &rs})
    EXPECT_FALSE(refused->response.retry) << refused->response.error;
}

TEST_F(AdversaryNodeTest, TracksThePolicyRejectsMalformedOnesAndChecksTheDimension) {
  ros::Publisher& pub = policy_publisher();
  // A malformed policy first: counted, and the node keeps working.
  PolicySnapshot s;
  s.version = 1;
  s.algorithm = "ppo";
  s.policy.network = nn::Network::mlp(5, {8}, 2, nn::Activation::kTanh, nn::Activation::kIdentity);
  s.policy.log_std = {0.0f, 0.0f};
  PolicyParams bad = to_msg(s);
  bad.policy.parameters.pop_back();
  pub.publish(test::signed_msg(bad, pub.getTopic()));
  ros::Duration(0.5).sleep();
  pub.publish(test::signed_msg(to_msg(s), pub.getTopic()));
  // Once the good policy (5 inputs) is in, an 11-dimensional batch is refused.
  bool refused = false;
  for (int attempt = 0; attempt < 50 && !refused; ++attempt) {
    Perturb wrong = make_request("random", 0.1, 2, 11);
    ASSERT_TRUE(test::signed_call(client_, wrong));
    refused = !wrong.response.ok;
    if (refused) {
      EXPECT_EQ(wrong.response.error,
                "observation_size 11 does not match the policy's input size 5");
    }
    ros::Duration(0.1).sleep();
  }
  EXPECT_TRUE(refused);
  Perturb right = make_request("random", 0.1, 2, 5);
  ASSERT_TRUE(test::signed_call(client_, right));
  EXPECT_TRUE(right.response.ok);
  // The diagnostics count the rejected policy message, and time the calls it handled: the
  // handler's mean includes the answer's.
  bool counted = false;
  double handler_us = 0, answer_us = 0;
  ros::Subscriber sub = nh_.subscribe<diagnostic_msgs::DiagnosticArray>(
      "/diagnostics", 10, [&](const diagnostic_msgs::DiagnosticArray::ConstPtr& msg) {
        for (const auto& status : msg->status) {
          for (const auto& kv : status.values) {
            if (kv.key == "rejected.policy" && kv.value == "1") counted = true;
            if (kv.key == "perturb_handler_mean_us") handler_us = std::stod(kv.value);
            if (kv.key == "perturb_answer_mean_us") answer_us = std::stod(kv.value);
          }
        }
      });
  for (int i = 0; i < 50 && !(counted && handler_us > 0); ++i) {
    ros::spinOnce();
    ros::Duration(0.1).sleep();
  }
  EXPECT_TRUE(counted);
  EXPECT_GT(answer_us, 0.0);
  EXPECT_GE(handler_us, answer_us);
}

// A PPO policy of 11 inputs whose value rises with the observation's entries (falls if
// !rising): the critic attack, which lowers the value, moves observations down (up).
PolicyParams monotone_value_policy(uint64_t learner_epoch, uint64_t version, bool rising) {
  PolicySnapshot s;
  s.version = version;
  s.algorithm = "ppo";
  s.policy.network = nn::Network::mlp(11, {8}, 2, nn::Activation::kTanh, nn::Activation::kIdentity);
  s.policy.log_std = {0.0f, 0.0f};
  nn::Network value =
      nn::Network::mlp(11, {4}, 1, nn::Activation::kTanh, nn::Activation::kIdentity);
  std::vector<float> params(value.parameters().size(), 0.1f);
  // The output layer (its 4 weights and bias, stored last) sets the sign.
  for (size_t i = params.size() - 5; i < params.size(); ++i) params[i] = rising ? 0.1f : -0.1f;
  value.set_parameters(params);
  s.value = value;
  PolicyParams msg = to_msg(s);
  msg.learner_epoch = learner_epoch;
  return msg;
}

// The critic attack's mean move over the batch, for a request naming (learner_epoch, version).
double mean_critic_move(ros::ServiceClient& client, uint64_t learner_epoch, uint64_t version) {
  Perturb srv = make_request("critic", 0.1, 4, 11);
  srv.request.learner_epoch = learner_epoch;
  srv.request.policy_version = version;
  EXPECT_TRUE(test::signed_call(client, srv));
  EXPECT_TRUE(srv.response.ok) << srv.response.error;
  if (srv.response.observations.size() != srv.request.observations.size()) return 0;
  double move = 0;
  for (size_t i = 0; i < srv.request.observations.size(); ++i)
    move += srv.response.observations[i] - srv.request.observations[i];
  return move / static_cast<double>(srv.request.observations.size());
}

// The victim is the version the request names (the actor's), not the newest here: one on its way
// is waited for (~policy_wait, 5 s in this test), one replaced here is still kept. Publishing
// and an actor's call race on separate connections; the attack once used whichever was newest.
TEST_F(AdversaryNodeTest, TheVictimIsTheVersionTheActorActsWith) {
  ros::Publisher& pub = policy_publisher();
  pub.publish(test::signed_msg(monotone_value_policy(42, 5, true), pub.getTopic()));
  double first = 0;
  for (int attempt = 0; attempt < 50 && !(first < 0); ++attempt) {
    first = mean_critic_move(client_, 42, 5);
    if (!(first < 0)) ros::Duration(0.1).sleep();
  }
  ASSERT_LT(first, -0.05) << "version 5 (rising value) never attacked";
  // Version 6 (falling value) is asked for before it is published.
  ros::ServiceClient other = nh_.serviceClient<Perturb>("perturb");
  std::future<double> ahead =
      std::async(std::launch::async, [&] { return mean_critic_move(other, 42, 6); });
  ros::WallDuration(0.3).sleep();
  pub.publish(test::signed_msg(monotone_value_policy(42, 6, false), pub.getTopic()));
  ASSERT_EQ(ahead.wait_for(std::chrono::seconds(20)), std::future_status::ready);
  EXPECT_GT(ahead.get(), 0.05) << "version 6 was asked for, version 5 was attacked";
  // An actor still acting with version 5 gets version 5 attacked.
  EXPECT_LT(mean_critic_move(client_, 42, 5), -0.05) << "version 5 was asked for";
  EXPECT_GT(mean_critic_move(client_, 42, 6), 0.05);
}

// By hand: `rosservice call` is refused (the request is not signed), scripts/signed_call.py signs
// it with the graph's key and checks the answer's tag.
TEST_F(AdversaryNodeTest, ACallByHandIsRefusedUnsignedAndAnsweredThroughSignedCall) {
  // The earlier tests' policy (latched) has 11 inputs.
  const std::string request =
      "'{attack: none, eps: 0.1, batch: 1, observation_size: 11, observations: [0.5, 1.5, 0, 0, "
      "0, 0, 0, 0, 0, 0, 0]}'";
  const std::string service = ros::names::resolve("perturb");
  const test::ToolResult plain = test::run_tool("rosservice call " + service, request);
  EXPECT_NE(plain.out.find("ok: False"), std::string::npos) << plain.out;
  EXPECT_NE(plain.out.find("not signed with the graph's key"), std::string::npos) << plain.out;
  const std::string tool = "python3 " + std::string(SA_RL_SOURCE_DIR) + "/scripts/signed_call.py";
  const test::ToolResult by_hand = test::run_tool(tool + " " + service, request);
  EXPECT_EQ(by_hand.exit_code, 0) << by_hand.out;
  EXPECT_NE(by_hand.out.find("ok: True"), std::string::npos) << by_hand.out;
  EXPECT_NE(by_hand.out.find("observations: [0.5, 1.5, 0.0"), std::string::npos) << by_hand.out;
  EXPECT_EQ(by_hand.out.find("auth:"), std::string::npos) << by_hand.out;
  // Another key: the adversary refuses, and its answer fails this key's check (exit 1).
  test::ScratchDir dir("signed_call_key");
  std::filesystem::create_directories(dir.path());
  const std::string wrong = (dir.path() / "wrong.key").string();
  auth::Key::create(wrong);
  const test::ToolResult foreign =
      test::run_tool(tool + " --key-file " + wrong + " " + service, request);
  EXPECT_EQ(foreign.exit_code, 1) << foreign.out;
  EXPECT_NE(foreign.out.find("ok: False"), std::string::npos) << foreign.out;
}

}  // namespace
}  // namespace sa_rl::ros_bridge

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_adversary_node");
  ros::AsyncSpinner spinner(1);
  spinner.start();
  return RUN_ALL_TESTS();
}
