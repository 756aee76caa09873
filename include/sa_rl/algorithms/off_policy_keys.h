#pragma once

// The settings DDPG and DQN share (batch, replay, update ratio, publishing, model selection, the
// regularizer's weight and schedule): one struct both configs derive from, read by one key table
// so that the keys mean and check the same for both. Each algorithm's table lists its own keys
// then these.

#include <cstdint>

#include "sa_rl/bounds/bounds.h"
#include "sa_rl/common/config.h"

namespace sa_rl::algorithms {

// Defaults are the algorithm's (each config's constructor sets its reference's).
struct OffPolicyConfig {
  int batch_size = 64;
  double gamma = 0.99;
  int64_t replay_capacity = 1000000;
  int64_t warmup_steps = 10000;  // uniform random actions and no update before
  double updates_per_step = 1.0;
  int64_t total_steps = 2000000;  // env steps of a run (schedules, ETA)
  // false (the references): a time-limit truncation is stored as terminal (done = 1); true: the
  // transition bootstraps from the episode's last observation.
  bool bootstrap_truncated = false;
  int publish_every = 200;  // updates between published policy versions
  // Model selection: every eval_every env steps (after the warm-up; 0: never), eval_episodes
  // deterministic episodes; the best mean is kept as the run's model ("best").
  int64_t eval_every = 10000;
  int eval_episodes = 20;
  int64_t rate_slack = 256;  // env steps the actors may run ahead of the update ratio
  double kappa = 1.0;        // the regularizer's weight
  int64_t eps_start_steps = 1000000, eps_ramp_steps = 500000;  // its eps schedule
  bounds::Method convex_inner = bounds::Method::kCrownIbp;
};

const KeyTable<OffPolicyConfig>& off_policy_keys();

// A regularizer without a radius trains nothing robust: refused, naming the key.
template <typename Config>
void check_regularized_has_eps(const ConfigNode& node, const Config& c) {
  if (c.regularizer != Config::Regularizer::kNone && !(c.robust_eps > 0)) {
    (node.has("robust_eps") ? node["robust_eps"] : node["regularizer"])
        .fail("a regularized config needs robust_eps > 0");
  }
}

}  // namespace sa_rl::algorithms
