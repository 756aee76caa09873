// The graph's authentication over the real message types (ros/auth.h), without a master: every
// message and service part the nodes sign ends with its Auth field, so the tag covers every other
// field; a changed field, another channel, a replay, another key or no tag are refused, each
// counted by kind; an answer is bound to its request.
#include <gtest/gtest.h>
#include <ros/serialization.h>
#include <sys/stat.h>

#include <fstream>

#include "sa_rl/ActorStatus.h"
#include "sa_rl/Certificate.h"
#include "sa_rl/Certify.h"
#include "sa_rl/EpisodeStats.h"
#include "sa_rl/LoadCheckpoint.h"
#include "sa_rl/Perturb.h"
#include "sa_rl/PolicyParams.h"
#include "sa_rl/Rollout.h"
#include "sa_rl/SaveCheckpoint.h"
#include "sa_rl/StepCredits.h"
#include "sa_rl/TrainStats.h"
#include "sa_rl/common/error.h"
#include "sa_rl/ros/auth.h"
#include "tool_runner.h"

namespace sa_rl::ros_bridge {
namespace {

auth::Key key(uint8_t seed) {
  auth::Digest d{};
  for (size_t i = 0; i < d.size(); ++i) d[i] = static_cast<uint8_t>(seed + 7 * i);
  return auth::Key::from_bytes(d);
}

template <class M>
std::vector<uint8_t> bytes_of(const M& m) {
  namespace ser = ros::serialization;
  std::vector<uint8_t> b(ser::serializationLength(m));
  ser::OStream s(b.data(), static_cast<uint32_t>(b.size()));
  ser::serialize(s, m);
  return b;
}

template <class M>
class SignedParts : public ::testing::Test {};
using Parts =
    ::testing::Types<ActorStatus, Certificate, EpisodeStats, PolicyParams, Rollout, StepCredits,
                     TrainStats, Certify::Request, Certify::Response, LoadCheckpoint::Request,
                     LoadCheckpoint::Response, Perturb::Request, Perturb::Response,
                     SaveCheckpoint::Request, SaveCheckpoint::Response>;
TYPED_TEST_SUITE(SignedParts, Parts);

// The tag covers everything before the Auth field, so it must be the last: the serialization of
// a signed message ends with its Auth's.
TYPED_TEST(SignedParts, EndWithTheirAuthField) {
  TypeParam m;
  GraphAuth(key(1), "/probe_sender").sign(m, "/channel");
  const std::vector<uint8_t> all = bytes_of(m), tail = bytes_of(m.auth);
  ASSERT_EQ(m.auth.tag.size(), 32u);
  ASSERT_GE(all.size(), tail.size());
  EXPECT_TRUE(std::equal(tail.begin(), tail.end(), all.end() - static_cast<long>(tail.size())));
}

TEST(GraphAuth, RefusesChangedMovedReplayedForeignAndUnsignedMessages) {
  const GraphAuth actor(key(1), "/actor0"), learner(key(1), "/learner"),
      stranger(key(2), "/actor0");
  RejectionCounter rejections("test");
  Rollout r;
  r.actor_id = 3;
  r.sequence = 12;
  r.rewards = {1.0f, 2.0f};
  actor.sign(r, "/rollouts");
  EXPECT_TRUE(learner.check(r, "/rollouts", rejections));
  EXPECT_FALSE(learner.check(r, "/rollouts", rejections));  // the same message again
  Rollout next = r;
  actor.sign(next, "/rollouts");
  Rollout changed = next;
  changed.rewards[1] = 3.0f;
  EXPECT_FALSE(learner.check(changed, "/rollouts", rejections));
  changed = next;
  changed.sequence += 1;
  EXPECT_FALSE(learner.check(changed, "/rollouts", rejections));
  EXPECT_FALSE(learner.check(next, "/other/rollouts", rejections));  // moved to another topic
  Rollout foreign = next;
  stranger.sign(foreign, "/rollouts");
  EXPECT_FALSE(learner.check(foreign, "/rollouts", rejections));
  Rollout unsigned_chunk = next;
  unsigned_chunk.auth = Auth();
  EXPECT_FALSE(learner.check(unsigned_chunk, "/rollouts", rejections));
  EXPECT_TRUE(learner.check(next, "/rollouts", rejections));  // untouched, it is still good
  const std::map<std::string, long> counts = rejections.counts();
  EXPECT_EQ(counts.at("auth.rollouts.replayed"), 1);
  EXPECT_EQ(counts.at("auth.rollouts.bad_tag"), 4);
  EXPECT_EQ(counts.at("auth.rollouts.unsigned"), 1);
  EXPECT_EQ(rejections.total(), 6);
}

// roscpp's publisher writes the header's seq after signing: it is not covered, the rest is.
TEST(GraphAuth, TheHeadersSeqIsLeftToThePublisher) {
  const GraphAuth actor(key(1), "/actor0"), learner(key(1), "/learner");
  RejectionCounter rejections("test");
  ActorStatus s;
  s.header.stamp = ros::Time(12, 34);
  s.state = "collecting";
  actor.sign(s, "/actor_status");
  s.header.seq = 17;
  EXPECT_TRUE(learner.check(s, "/actor_status", rejections));
  actor.sign(s, "/actor_status");
  s.header.stamp = ros::Time(12, 35);
  EXPECT_FALSE(learner.check(s, "/actor_status", rejections));
}

TEST(GraphAuth, AnAnswerIsBoundToItsRequest) {
  const GraphAuth actor(key(1), "/actor0"), adversary(key(1), "/adversary");
  RejectionCounter rejections("test");
  Perturb first, second;
  first.request.observations = {1.0f};
  second.request.observations = {1.0f};
  actor.sign_request(first.request, "/perturb");
  actor.sign_request(second.request, "/perturb");
  ASSERT_TRUE(adversary.check_request(first.request, "/perturb", rejections));
  ASSERT_TRUE(adversary.check_request(second.request, "/perturb", rejections));
  first.response.ok = true;
  first.response.observations = {0.5f};
  adversary.sign_response(first.response, first.request, "/perturb");
  std::string why;
  EXPECT_TRUE(actor.check_response(first.response, first.request.auth.tag, "/perturb", &why));
  // The first answer handed back for the second call (the same request bytes): refused.
  EXPECT_FALSE(actor.check_response(first.response, second.request.auth.tag, "/perturb", &why));
  EXPECT_NE(why.find("not signed for this call"), std::string::npos) << why;
  Perturb::Response altered = first.response;
  altered.observations[0] = 0.0f;
  EXPECT_FALSE(actor.check_response(altered, first.request.auth.tag, "/perturb", &why));
  Perturb::Response unsigned_answer = first.response;
  unsigned_answer.auth = Auth();
  EXPECT_FALSE(actor.check_response(unsigned_answer, first.request.auth.tag, "/perturb", &why));
  EXPECT_NE(why.find("unsigned"), std::string::npos) << why;
  // Requests on another service do not pass as this one's.
  EXPECT_FALSE(adversary.check_request(first.request, "/certify", rejections));
  EXPECT_EQ(rejections.counts().at("auth.certify.request.bad_tag"), 1);
}

TEST(GraphAuth, OffSignsAndChecksNothing) {
  const GraphAuth off;
  RejectionCounter rejections("test");
  ActorStatus s;
  off.sign(s, "/actor_status");
  EXPECT_TRUE(s.auth.tag.empty());
  EXPECT_TRUE(off.check(s, "/actor_status", rejections));
  EXPECT_FALSE(off.enabled());
  const GraphAuth on(key(1), "/learner");
  EXPECT_FALSE(on.check(s, "/actor_status", rejections));
}

TEST(GraphAuth, TheDefaultKeyIsNamedAfterTheMaster) {
  EXPECT_EQ(default_auth_key_path("http://localhost:11311/", "/home/u/.ros"),
            "/home/u/.ros/sa_rl/keys/localhost_11311.key");
  EXPECT_EQ(default_auth_key_path("http://10.0.0.2:11411", "/r"), "/r/sa_rl/keys/10.0.0.2_11411.key");
  EXPECT_EQ(default_auth_key_path("http://a/b:1/", "/r"), "/r/sa_rl/keys/a_b_1.key");
}

// `./sarl key PATH` (scripts/graph_key.py) makes the nodes' key files: owner-only, 64 hex digits,
// never overwritten, read by the core as its own.
TEST(GraphKey, TheScriptMakesKeysTheNodesRead) {
  test::ScratchDir dir("graph_key");
  const std::string path = (dir.path() / "keys" / "graph.key").string();
  const std::string tool = "python3 " + std::string(SA_RL_SOURCE_DIR) + "/scripts/graph_key.py ";
  const test::ToolResult made = test::run_tool(tool + path, "");
  ASSERT_EQ(made.exit_code, 0) << made.out;
  EXPECT_NE(made.out.find(path), std::string::npos) << made.out;
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  const auth::Key key = auth::Key::load(path);
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line.size(), 64u);
  const test::ToolResult again = test::run_tool(tool + path, "");
  EXPECT_EQ(again.exit_code, 2);
  EXPECT_NE(again.out.find("never overwritten"), std::string::npos) << again.out;
  EXPECT_EQ(auth::Key::load(path).bytes(), key.bytes());  // untouched
  ::chmod(path.c_str(), 0644);
  EXPECT_THROW(auth::Key::load(path), InputError);
}

}  // namespace
}  // namespace sa_rl::ros_bridge
