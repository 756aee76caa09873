#include <gtest/gtest.h>

#include <set>
#include <sstream>
#include <string>

#include "input_error.h"
#include "sa_rl/algorithms/ddpg.h"
#include "sa_rl/algorithms/dqn.h"
#include "sa_rl/algorithms/off_policy_keys.h"

namespace sa_rl::algorithms {
namespace {

struct SharedKey {
  const char* name;
  const char* good;  // differs from both algorithms' defaults
  double value;      // what the field must hold after reading `good`
  const char* bad;
};

const SharedKey kKeys[] = {
    {"batch_size", "48", 48, "0"},           {"gamma", "0.95", 0.95, "1.5"},
    {"replay_capacity", "5000", 5000, "-1"}, {"updates_per_step", "0.5", 0.5, "0"},
    {"total_steps", "123456", 123456, "0"},  {"bootstrap_truncated", "true", 1, "maybe"},
    {"publish_every", "7", 7, "0"},          {"eval_every", "2500", 2500, "-5"},
    {"eval_episodes", "3", 3, "0"},          {"rate_slack", "64", 64, "0"},
    {"kappa", "0.25", 0.25, "-1"},           {"eps_start_steps", "777", 777, "-1"},
    {"eps_ramp_steps", "888", 888, "1.5"},   {"convex_inner", "crown", 1, "ibp"},
    {"warmup_steps", "4321", 4321, "-1"},
};

// The test's own map from a key to its field, so that a reader writing the wrong field fails.
template <typename Config>
double field(const Config& c, const std::string& key) {
  if (key == "batch_size") return c.batch_size;
  if (key == "gamma") return c.gamma;
  if (key == "replay_capacity") return static_cast<double>(c.replay_capacity);
  if (key == "updates_per_step") return c.updates_per_step;
  if (key == "total_steps") return static_cast<double>(c.total_steps);
  if (key == "bootstrap_truncated") return c.bootstrap_truncated ? 1 : 0;
  if (key == "publish_every") return c.publish_every;
  if (key == "eval_every") return static_cast<double>(c.eval_every);
  if (key == "eval_episodes") return c.eval_episodes;
  if (key == "rate_slack") return static_cast<double>(c.rate_slack);
  if (key == "warmup_steps") return static_cast<double>(c.warmup_steps);
  if (key == "kappa") return c.kappa;
  if (key == "eps_start_steps") return static_cast<double>(c.eps_start_steps);
  if (key == "eps_ramp_steps") return static_cast<double>(c.eps_ramp_steps);
  if (key == "convex_inner") return c.convex_inner == bounds::Method::kCrown ? 1 : 0;
  ADD_FAILURE() << "no field for " << key;
  return -1;
}

template <typename Config>
std::string error_of(const std::string& yaml) {
  return test::input_error_of(
      [&] { Config::from_config(ConfigNode::from_string(yaml, "c.yaml")); });
}

TEST(OffPolicyKeys, DdpgAndDqnReadAndCheckEverySharedKeyAlike) {
  std::set<std::string> tested;
  for (const SharedKey& k : kKeys) {
    SCOPED_TRACE(k.name);
    tested.insert(k.name);
    const std::string good = std::string(k.name) + ": " + k.good + "\n";
    const DdpgConfig d = DdpgConfig::from_config(ConfigNode::from_string(good, "c.yaml"));
    const DqnConfig q = DqnConfig::from_config(ConfigNode::from_string(good, "c.yaml"));
    EXPECT_DOUBLE_EQ(field(d, k.name), k.value);
    EXPECT_DOUBLE_EQ(field(q, k.name), k.value);
    EXPECT_NE(field(DdpgConfig{}, k.name), k.value);
    EXPECT_NE(field(DqnConfig{}, k.name), k.value);

    const std::string bad = std::string(k.name) + ": " + k.bad + "\n";
    const std::string message = error_of<DdpgConfig>(bad);
    EXPECT_EQ(message.rfind(std::string("c.yaml: ") + k.name + ": ", 0), 0u) << message;
    EXPECT_EQ(error_of<DqnConfig>(bad), message);
  }
  // The table above covers every shared key, and each algorithm lists them all once.
  std::set<std::string> shared;
  for (const std::string& key : off_policy_keys().names()) shared.insert(key);
  EXPECT_EQ(shared, tested);
  for (const std::string& message :
       {error_of<DdpgConfig>("nope: 1\n"), error_of<DqnConfig>("nope: 1\n")}) {
    const size_t open = message.find("(allowed: "), close = message.rfind(')');
    ASSERT_NE(open, std::string::npos) << message;
    std::multiset<std::string> allowed;
    std::stringstream list(message.substr(open + 10, close - open - 10));
    for (std::string key; std::getline(list >> std::ws, key, ',');) allowed.insert(key);
    for (const std::string& key : shared)
      EXPECT_EQ(allowed.count(key), 1u) << key << ": " << message;
    EXPECT_EQ(std::set<std::string>(allowed.begin(), allowed.end()).size(), allowed.size());
  }
}

TEST(OffPolicyKeys, ARegularizerWithoutARadiusIsRefusedNamingTheKey) {
  EXPECT_EQ(error_of<DdpgConfig>("regularizer: sgld\n"),
            "c.yaml: regularizer: a regularized config needs robust_eps > 0");
  EXPECT_EQ(error_of<DqnConfig>("regularizer: pgd\nrobust_eps: 0\n"),
            "c.yaml: robust_eps: a regularized config needs robust_eps > 0");
  EXPECT_EQ(error_of<DqnConfig>("regularizer: none\n"), "");
}

}  // namespace
}  // namespace sa_rl::algorithms
