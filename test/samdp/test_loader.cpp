#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "sa_rl/common/error.h"
#include "sa_rl/samdp/samdp.h"

namespace sa_rl::samdp {
namespace {

const std::string kGood = R"(gamma: 0.9
states: [S1, S2]
actions: [A1, A2]
transitions:
  - {s: S1, a: A1, next: S1, p: 1.0, r: 0.0}
  - {s: S1, a: A2, next: S2, p: 0.25, r: 1.0}
  - {s: S1, a: A2, next: S1, p: 0.75, r: 0.0}
  - {s: S2, a: A1, next: S2, p: 1.0, r: 1.0}
  - {s: S2, a: A2, next: S1, p: 1.0, r: 0.0}
perturbation:
  S1: [S1, S2]
  S2: [S2]
policy:
  S1: [0.25, 0.75]
  S2: [1.0, 0.0]
)";

class LoaderTest : public ::testing::Test {
 protected:
  std::string write(const std::string& text) {
    const std::string path =
        std::filesystem::temp_directory_path() /
        ("sa_rl_samdp_" + std::to_string(::getpid()) + "_" + std::to_string(n_++) + ".yaml");
    std::ofstream(path) << text;
    paths_.push_back(path);
    return path;
  }
  // The error for the good model with `from` replaced by `to`.
  std::string error_with(const std::string& from, const std::string& to) {
    std::string text = kGood;
    const size_t at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
    path_ = write(text);
    try {
      load_samdp(path_);
    } catch (const InputError& e) {
      // Every message starts with the file it is about.
      const std::string msg = e.what();
      EXPECT_EQ(msg.rfind(path_ + ": ", 0), 0u) << msg;
      return msg.substr(std::min(msg.size(), path_.size() + 2));
    }
    return "(no error)";
  }
  void TearDown() override {
    for (const auto& p : paths_) std::remove(p.c_str());
  }
  std::string path_;  // the file of the last error_with()

 private:
  std::vector<std::string> paths_;
  int n_ = 0;
};

TEST_F(LoaderTest, LoadsAGoodModel) {
  const SamdpModel m = load_samdp(write(kGood));
  EXPECT_EQ(m.samdp.mdp.gamma, 0.9);
  EXPECT_EQ(m.samdp.state_names, (std::vector<std::string>{"S1", "S2"}));
  ASSERT_EQ(m.samdp.mdp.at(0, 1).size(), 2u);
  EXPECT_EQ(m.samdp.mdp.at(0, 1)[0].next, 1);
  EXPECT_EQ(m.samdp.mdp.at(0, 1)[0].probability, 0.25);
  EXPECT_EQ(m.samdp.perturbation[0], (std::vector<int>{0, 1}));
  ASSERT_TRUE(m.policy.has_value());
  EXPECT_EQ((*m.policy)(0, 1), 0.75);
}

TEST_F(LoaderTest, ErrorsNameTheFileTheKeyAndWhatWasExpected) {
  EXPECT_EQ(error_with("gamma: 0.9\n", ""), "gamma: missing key");
  EXPECT_EQ(error_with("gamma: 0.9", "gamma: 1.0"),
            "gamma: expected a discount factor in [0, 1), got \"1.0\"");
  EXPECT_EQ(error_with("gamma: 0.9", "gamma: -0.1"),
            "gamma: expected a discount factor in [0, 1), got \"-0.1\"");
  EXPECT_EQ(error_with("next: S2, p: 0.25", "next: S9, p: 0.25"),
            "transitions[1].next: unknown state 'S9' (states: S1, S2)");
  EXPECT_EQ(error_with("{s: S2, a: A2", "{s: S2, a: A3"),
            "transitions[4].a: unknown action 'A3' (actions: A1, A2)");
  EXPECT_EQ(error_with("p: 0.75", "p: 0.7"),
            "transitions: probabilities of (S1, A2) sum to 0.95, expected 1 (within 1e-9)");
  EXPECT_EQ(error_with("  - {s: S2, a: A2, next: S1, p: 1.0, r: 0.0}\n", ""),
            "transitions: probabilities of (S2, A2) sum to 0, expected 1 (within 1e-9)");
  EXPECT_EQ(error_with("p: 0.25", "p: x"), "transitions[1].p: expected a number, got \"x\"");
  EXPECT_EQ(error_with("  S2: [S2]\npolicy", "  S2: []\npolicy"),
            "perturbation.S2: expected a non-empty list of states (B(s) may not be empty)");
  EXPECT_EQ(error_with("  S2: [S2]\npolicy", "policy"), "perturbation.S2: missing key");
  EXPECT_EQ(error_with("  S2: [S2]\npolicy", "  S2: [S2]\n  S7: [S2]\npolicy"),
            "perturbation: unknown state 'S7' (states: S1, S2)");
  EXPECT_EQ(error_with("S1: [0.25, 0.75]", "S1: [0.25, 0.5]"),
            "policy.S1: probabilities sum to 0.75, expected 1 (within 1e-9)");
  EXPECT_EQ(error_with("S1: [0.25, 0.75]", "S1: [1.0]"),
            "policy.S1: expected 2 probabilities (one per action: A1, A2)");
  EXPECT_EQ(error_with("states: [S1, S2]", "states: []"),
            "states: expected a non-empty list of states");
  EXPECT_EQ(error_with("states: [S1, S2]", "states: [S1, S1]"), "states[1]: duplicate name 'S1'");
  EXPECT_EQ(
      error_with("r: 1.0}\n  - {s: S1, a: A2, next: S1", "r: 1.0}\n  - {s: S1, a: A2, next: S2"),
      "transitions[2]: duplicate row for (S1, A2, S2)");
}

TEST_F(LoaderTest, ProbabilitiesWithinTheToleranceAreAccepted) {
  std::string text = kGood;
  text.replace(text.find("p: 0.75"), 7, "p: 0.7500000000005");
  EXPECT_NO_THROW(load_samdp(write(text)));
}

TEST_F(LoaderTest, SeparatePolicyFile) {
  const SamdpModel m = load_samdp(write(kGood));
  const Policy p = load_policy(write("policy:\n  S1: [1, 0]\n  S2: [0.5, 0.5]\n"), m.samdp);
  EXPECT_EQ(p(1, 0), 0.5);
  const std::string bad = write("policy:\n  S1: [1, 0]\n");
  try {
    load_policy(bad, m.samdp);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), bad + ": policy.S2: missing key");
  }
}

}  // namespace
}  // namespace sa_rl::samdp
