#pragma once

// The config keys DDPG and DQN share (batch, replay, update ratio, publishing, model selection,
// the regularizer's weight and schedule), read in one place so that they mean and check the same
// for both. Each algorithm's reader tries these first and lists them after its own keys.

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "sa_rl/bounds/bounds.h"
#include "sa_rl/common/config.h"

namespace sa_rl::algorithms {

template <typename Config>
using KeyReaders = std::vector<std::pair<const char*, void (*)(const ConfigNode&, Config&)>>;

// Config: any struct with the fields of these names (DdpgConfig, DqnConfig).
template <typename Config>
const KeyReaders<Config>& off_policy_key_readers() {
  using C = Config;
  using V = ConfigNode;
  static const KeyReaders<Config> readers = {
      {"batch_size", [](const V& v, C& c) { c.batch_size = int_in_range(v, 1, 1 << 16); }},
      {"gamma", [](const V& v, C& c) { c.gamma = number_in_range(v, 0, 1); }},
      {"replay_capacity",
       [](const V& v, C& c) { c.replay_capacity = int64_in_range(v, 1, 1 << 26); }},
      {"updates_per_step",
       [](const V& v, C& c) { c.updates_per_step = number_in_range(v, 0, 1e3, true); }},
      {"warmup_steps",
       [](const V& v, C& c) { c.warmup_steps = int64_in_range(v, 0, kMaxConfigSteps); }},
      {"total_steps", [](const V& v, C& c) { c.total_steps = int64_in_range(v, 1, kMaxConfigSteps); }},
      {"bootstrap_truncated", [](const V& v, C& c) { c.bootstrap_truncated = v.as_bool(); }},
      {"publish_every", [](const V& v, C& c) { c.publish_every = int_in_range(v, 1, 1 << 24); }},
      {"eval_every", [](const V& v, C& c) { c.eval_every = int64_in_range(v, 0, kMaxConfigSteps); }},
      {"eval_episodes", [](const V& v, C& c) { c.eval_episodes = int_in_range(v, 1, 10000); }},
      {"rate_slack", [](const V& v, C& c) { c.rate_slack = int64_in_range(v, 1, 1 << 24); }},
      {"kappa", [](const V& v, C& c) { c.kappa = number_in_range(v, 0, 1e9); }},
      {"eps_start_steps",
       [](const V& v, C& c) { c.eps_start_steps = int64_in_range(v, 0, kMaxConfigSteps); }},
      {"eps_ramp_steps",
       [](const V& v, C& c) { c.eps_ramp_steps = int64_in_range(v, 0, kMaxConfigSteps); }},
      {"convex_inner",
       [](const V& v, C& c) {
         c.convex_inner = one_of<bounds::Method>(
             v, {{"crown-ibp", bounds::Method::kCrownIbp}, {"crown", bounds::Method::kCrown}});
       }},
  };
  return readers;
}

// Reads `key` into `c` when it is a shared key; false otherwise.
template <typename Config>
bool read_off_policy_key(const std::string& key, const ConfigNode& value, Config& c) {
  for (const auto& [name, read] : off_policy_key_readers<Config>()) {
    if (key == name) {
      read(value, c);
      return true;
    }
  }
  return false;
}

// An algorithm's own keys followed by the shared ones: what its config allows.
template <typename Config>
std::vector<std::string> with_off_policy_keys(std::vector<std::string> own) {
  for (const auto& reader : off_policy_key_readers<Config>()) own.emplace_back(reader.first);
  return own;
}

// A regularizer without a radius trains nothing robust: refused, naming the key.
template <typename Config>
void check_regularized_has_eps(const ConfigNode& node, const Config& c) {
  if (c.regularizer != Config::Regularizer::kNone && !(c.robust_eps > 0)) {
    (node.has("robust_eps") ? node["robust_eps"] : node["regularizer"])
        .fail("a regularized config needs robust_eps > 0");
  }
}

}  // namespace sa_rl::algorithms
