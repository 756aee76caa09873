#include "sa_rl/algorithms/off_policy_keys.h"

namespace sa_rl::algorithms {

const KeyTable<OffPolicyConfig>& off_policy_keys() {
  using C = OffPolicyConfig;
  using V = ConfigNode;
  static const KeyTable<OffPolicyConfig> table{{
      {"batch_size", [](const V& v, C& c) { c.batch_size = int_in_range(v, 1, 1 << 16); }},
      {"gamma", [](const V& v, C& c) { c.gamma = number_in_range(v, 0, 1); }},
      {"replay_capacity",
       [](const V& v, C& c) { c.replay_capacity = int64_in_range(v, 1, 1 << 26); }},
      {"updates_per_step",
       [](const V& v, C& c) { c.updates_per_step = number_in_range(v, 0, 1e3, true); }},
      {"warmup_steps",
       [](const V& v, C& c) { c.warmup_steps = int64_in_range(v, 0, kMaxConfigSteps); }},
      {"total_steps",
       [](const V& v, C& c) { c.total_steps = int64_in_range(v, 1, kMaxConfigSteps); }},
      {"bootstrap_truncated", [](const V& v, C& c) { c.bootstrap_truncated = v.as_bool(); }},
      {"publish_every", [](const V& v, C& c) { c.publish_every = int_in_range(v, 1, 1 << 24); }},
      {"eval_every",
       [](const V& v, C& c) { c.eval_every = int64_in_range(v, 0, kMaxConfigSteps); }},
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
  }};
  return table;
}

}  // namespace sa_rl::algorithms
