// Message authentication (common/auth.h): OpenSSL's HMAC-SHA256 against RFC 4231's vectors; the
// key file (created private, never overwritten, refused when others may read it or when
// malformed); tags that change with every field; the verifier accepting genuine messages in
// order and refusing forged, altered and replayed ones.

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <thread>
#include <vector>

#include "input_error.h"
#include "sa_rl/common/auth.h"
#include "sa_rl/common/error.h"
#include "tool_runner.h"

namespace sa_rl::auth {
namespace {

std::string hex(const Digest& d) {
  std::string s;
  char b[3];
  for (uint8_t x : d) {
    std::snprintf(b, sizeof b, "%02x", x);
    s += b;
  }
  return s;
}

const uint8_t* bytes(const std::string& s) { return reinterpret_cast<const uint8_t*>(s.data()); }

TEST(Auth, HmacSha256IsRfc4231s) {
  // Test case 2: key "Jefe".
  const std::string key = "Jefe", data = "what do ya want for nothing?";
  EXPECT_EQ(hex(hmac_sha256(bytes(key), key.size(), bytes(data), data.size())),
            "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843");
  // Test case 1: 20 bytes of 0x0b, "Hi There".
  const std::string key1(20, '\x0b'), data1 = "Hi There";
  EXPECT_EQ(hex(hmac_sha256(bytes(key1), key1.size(), bytes(data1), data1.size())),
            "b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7");
}

TEST(Auth, KeyFileIsPrivateNeverOverwrittenAndChecked) {
  const test::ScratchDir scratch("auth_key");
  const std::string path = (scratch.path() / "graph" / "auth.key").string();
  const Key created = Key::create(path);
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  ASSERT_EQ(::stat((scratch.path() / "graph").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0700u);
  EXPECT_EQ(Key::load(path).bytes(), created.bytes());
  EXPECT_EQ(Key::load_or_create(path).bytes(), created.bytes());
  EXPECT_NE(test::input_error_of([&] { Key::create(path); }).find("exists already"),
            std::string::npos);
  EXPECT_NE(Key::create((scratch.path() / "other.key").string()).bytes(), created.bytes());
  // Readable by others: refused, naming the mode and the fix.
  ::chmod(path.c_str(), 0644);
  const std::string open = test::input_error_of([&] { Key::load(path); });
  EXPECT_NE(open.find("mode 644"), std::string::npos) << open;
  EXPECT_NE(open.find("chmod 600"), std::string::npos) << open;
  const std::string bad = (scratch.path() / "bad.key").string();
  {
    std::ofstream(bad) << "not a key\n";
  }
  ::chmod(bad.c_str(), 0600);
  EXPECT_NE(test::input_error_of([&] { Key::load(bad); }).find("64 hex digits"), std::string::npos);
  EXPECT_NE(test::input_error_of([&] { Key::load(path + ".missing"); }).find("no such file"),
            std::string::npos);
}

TEST(Auth, TheTagCoversEveryField) {
  Digest k{};
  k[0] = 7;
  const Key key = Key::from_bytes(k);
  const std::string payload = "rollout bytes";
  Stamp s{"actor0", 11, 3, {}};
  const Digest base = tag_of(key, "rollouts", s, bytes(payload), payload.size());
  std::set<std::string> tags{hex(base)};
  Stamp t = s;
  t.sender = "actor1";
  tags.insert(hex(tag_of(key, "rollouts", t, bytes(payload), payload.size())));
  t = s;
  t.epoch = 12;
  tags.insert(hex(tag_of(key, "rollouts", t, bytes(payload), payload.size())));
  t = s;
  t.counter = 4;
  tags.insert(hex(tag_of(key, "rollouts", t, bytes(payload), payload.size())));
  tags.insert(hex(tag_of(key, "actor_status", s, bytes(payload), payload.size())));
  const std::string altered = "rollout bytez";
  tags.insert(hex(tag_of(key, "rollouts", s, bytes(altered), altered.size())));
  // Length prefixes: moving a byte from one field to the next changes the tag.
  Stamp u = s;
  u.sender = "actor0r";
  tags.insert(hex(tag_of(key, "ollouts", u, bytes(payload), payload.size())));
  Digest k2 = k;
  k2[1] = 1;
  tags.insert(hex(tag_of(Key::from_bytes(k2), "rollouts", s, bytes(payload), payload.size())));
  EXPECT_EQ(tags.size(), 8u);
}

TEST(Auth, TheVerifierRefusesForgedAlteredAndReplayedMessages) {
  Digest k{};
  k[5] = 42;
  const Key key = Key::from_bytes(k);
  Signer actor(key, "actor0", 77);
  Verifier learner(key);
  const std::string chunk = "chunk 1", chunk2 = "chunk 2";
  const Stamp first = actor.sign("rollouts", bytes(chunk), chunk.size());
  const Stamp second = actor.sign("rollouts", bytes(chunk2), chunk2.size());
  EXPECT_EQ(first.counter, 1u);
  EXPECT_EQ(second.counter, 2u);
  using V = Verifier::Verdict;
  EXPECT_EQ(learner.verify("rollouts", first, bytes(chunk), chunk.size()), V::kAccepted);
  EXPECT_EQ(learner.verify("rollouts", second, bytes(chunk2), chunk2.size()), V::kAccepted);
  // A replay of a genuine message, an earlier one, an altered payload, another kind.
  EXPECT_EQ(learner.verify("rollouts", second, bytes(chunk2), chunk2.size()), V::kReplayed);
  EXPECT_EQ(learner.verify("rollouts", first, bytes(chunk), chunk.size()), V::kReplayed);
  EXPECT_EQ(learner.verify("rollouts", second, bytes(chunk), chunk.size()), V::kBadTag);
  EXPECT_EQ(learner.verify("actor_status", second, bytes(chunk2), chunk2.size()), V::kBadTag);
  // A forger without the key: its own key, or the genuine stamp with the counter moved ahead.
  Digest other{};
  other[5] = 43;
  Signer forger(Key::from_bytes(other), "actor0", 77);
  Stamp forged = forger.sign("rollouts", bytes(chunk), chunk.size());
  forged.counter = 100;
  EXPECT_EQ(learner.verify("rollouts", forged, bytes(chunk), chunk.size()), V::kBadTag);
  Stamp ahead = second;
  ahead.counter = 100;
  EXPECT_EQ(learner.verify("rollouts", ahead, bytes(chunk2), chunk2.size()), V::kBadTag);
  // A restarted sender (new epoch) starts its own sequence.
  Signer restarted(key, "actor0", 78);
  const Stamp again = restarted.sign("rollouts", bytes(chunk), chunk.size());
  EXPECT_EQ(learner.verify("rollouts", again, bytes(chunk), chunk.size()), V::kAccepted);
  // Its predecessor's messages are now replays, even those the verifier had not seen.
  const Stamp late = actor.sign("rollouts", bytes(chunk), chunk.size());
  EXPECT_EQ(learner.verify("rollouts", late, bytes(chunk), chunk.size()), V::kStaleEpoch);
  EXPECT_EQ(learner.verify("rollouts", first, bytes(chunk), chunk.size()), V::kStaleEpoch);
  EXPECT_TRUE(tag_matches(key, "rollouts", late, bytes(chunk), chunk.size()));
  EXPECT_FALSE(tag_matches(key, "rollouts", late, bytes(chunk2), chunk2.size()));
  EXPECT_STREQ(Verifier::verdict_name(V::kReplayed), "replayed");
}

// The tag is one HMAC over the documented encoding (what scripts/signed_call.py computes), with
// the per-thread context rekeyed whenever the key changes.
TEST(Auth, TheTagIsTheHmacOfTheLengthPrefixedFields) {
  auto encoding = [](const std::string& kind, const Stamp& s, const std::string& payload) {
    std::vector<uint8_t> d;
    auto u64 = [&](uint64_t v) {
      for (int k = 0; k < 8; ++k) d.push_back(static_cast<uint8_t>(v >> (8 * k)));
    };
    u64(kind.size());
    d.insert(d.end(), kind.begin(), kind.end());
    u64(s.sender.size());
    d.insert(d.end(), s.sender.begin(), s.sender.end());
    u64(s.epoch);
    u64(s.counter);
    u64(payload.size());
    d.insert(d.end(), payload.begin(), payload.end());
    return d;
  };
  Stamp s;
  s.sender = "/actor0";
  s.epoch = 1798131309232329243ull;
  s.counter = 77;
  const std::string payload(5000, 'x');
  for (uint8_t seed : {1, 2, 1, 3}) {
    Digest k{};
    k[7] = seed;
    const Key key = Key::from_bytes(k);
    const std::vector<uint8_t> d = encoding("/rollouts", s, payload);
    EXPECT_EQ(tag_of(key, "/rollouts", s, bytes(payload), payload.size()),
              hmac_sha256(k.data(), k.size(), d.data(), d.size()))
        << "key " << int(seed);
  }
}

TEST(Auth, OutOfOrderMessagesInsideTheWindowAreTakenOnceAndOlderOnesRefused) {
  Digest k{};
  k[0] = 9;
  const Key key = Key::from_bytes(k);
  Signer actor(key, "actor0", 5);
  Verifier adversary(key);
  const std::string call = "perturb request";
  std::vector<Stamp> stamps;
  for (int i = 0; i < 100; ++i) stamps.push_back(actor.sign("perturb", bytes(call), call.size()));
  using V = Verifier::Verdict;
  // Two concurrent calls arriving swapped: both taken, each once.
  EXPECT_EQ(adversary.verify("perturb", stamps[1], bytes(call), call.size()), V::kAccepted);
  EXPECT_EQ(adversary.verify("perturb", stamps[0], bytes(call), call.size()), V::kAccepted);
  EXPECT_EQ(adversary.verify("perturb", stamps[0], bytes(call), call.size()), V::kReplayed);
  EXPECT_EQ(adversary.verify("perturb", stamps[1], bytes(call), call.size()), V::kReplayed);
  // Counter 100 arrives: the window holds 37..100 (stamps[36..99]).
  EXPECT_EQ(adversary.verify("perturb", stamps[99], bytes(call), call.size()), V::kAccepted);
  EXPECT_EQ(adversary.verify("perturb", stamps[36], bytes(call), call.size()), V::kAccepted);
  EXPECT_EQ(adversary.verify("perturb", stamps[36], bytes(call), call.size()), V::kReplayed);
  EXPECT_EQ(adversary.verify("perturb", stamps[35], bytes(call), call.size()), V::kReplayed);
  EXPECT_EQ(adversary.verify("perturb", stamps[2], bytes(call), call.size()), V::kReplayed);
  EXPECT_EQ(Verifier::kWindow, 64u);
}

TEST(Auth, ASignerNumbersConcurrentMessagesOnce) {
  Digest k{};
  Signer s(Key::from_bytes(k), "learner", 1);
  std::vector<std::thread> threads;
  std::vector<std::vector<uint64_t>> counters(4);
  for (int i = 0; i < 4; ++i)
    threads.emplace_back([&, i] {
      for (int n = 0; n < 500; ++n) counters[i].push_back(s.sign("policy", nullptr, 0).counter);
    });
  for (std::thread& t : threads) t.join();
  std::set<uint64_t> all;
  for (const auto& c : counters) all.insert(c.begin(), c.end());
  EXPECT_EQ(all.size(), 2000u);
  EXPECT_EQ(*all.rbegin(), 2000u);
}

}  // namespace
}  // namespace sa_rl::auth
