// The price of the graph's tags (ros/auth.h): signing and checking the messages the nodes send
// most, beside serializing them (which roscpp does for every subscriber over TCP anyway).
//
// BM_Serialize/<message>: ros::serialization of the message, the transport's own cost.
// BM_Sign/<message>, BM_Check/<message>: GraphAuth::sign (serialize + HMAC-SHA256) and
// GraphAuth::check (the same + the replay table) of it.
// Messages: a Hopper-v3 on-policy rollout chunk (64 steps x 4 copies, 11 observations, 3 actions;
// ~40 KB), a Hopper PPO policy (64x64 policy and value networks, ~60 KB) and the perturb request
// of one attacked step of 4 copies (44 floats). Multiply by the graph's message rates for the
// share of its time (docs/benchmarks.md, "The price of the tags").

#include <benchmark/benchmark.h>
#include <ros/serialization.h>

#include "sa_rl/Perturb.h"
#include "sa_rl/PolicyParams.h"
#include "sa_rl/Rollout.h"
#include "sa_rl/ros/auth.h"

namespace {

using namespace sa_rl;
using namespace sa_rl::ros_bridge;

auth::Key bench_key() {
  auth::Digest d{};
  d[0] = 1;
  return auth::Key::from_bytes(d);
}

Rollout hopper_chunk() {
  const size_t t = 64, n = 4, obs = 11, act = 3;
  Rollout r;
  r.steps = t;
  r.envs = n;
  r.observation_size = obs;
  r.action_size = act;
  r.observations.assign(t * n * obs, 0.5f);
  r.policy_observations.assign(t * n * obs, 0.25f);
  r.actions.assign(t * n * act, 0.1f);
  r.rewards.assign(t * n, 1.0f);
  r.terminated.assign(t * n, 0);
  r.truncated.assign(t * n, 0);
  r.perturbed.assign(t * n, 1);
  r.log_probs.assign(t * n, -1.0f);
  r.values.assign(t * n, 10.0f);
  r.final_values.assign(t * n, 0.0f);
  r.last_values.assign(n, 10.0f);
  return r;
}

PolicyParams hopper_policy() {
  PolicyParams p;
  // 11 -> 64 -> 64 -> 3 and 11 -> 64 -> 64 -> 1: the parameter counts, in the JSON's layout.
  p.policy.architecture = std::string(600, 'a');
  p.policy.parameters.assign(11 * 64 + 64 + 64 * 64 + 64 + 64 * 3 + 3, 0.01f);
  p.value.architecture = std::string(600, 'a');
  p.value.parameters.assign(11 * 64 + 64 + 64 * 64 + 64 + 64 + 1, 0.01f);
  p.log_std.assign(3, -0.5f);
  p.observation_filter.mean.assign(11, 0.0);
  p.observation_filter.m2.assign(11, 1.0);
  return p;
}

Perturb::Request perturb_request() {
  Perturb::Request r;
  r.attack = "random";
  r.eps = 0.075;
  r.batch = 4;
  r.observation_size = 11;
  r.observations.assign(44, 0.3f);
  return r;
}

template <class M>
void BM_Serialize(benchmark::State& state, M msg) {
  namespace ser = ros::serialization;
  std::vector<uint8_t> buffer(ser::serializationLength(msg));
  for (auto _ : state) {
    ser::OStream s(buffer.data(), static_cast<uint32_t>(buffer.size()));
    ser::serialize(s, msg);
    benchmark::DoNotOptimize(buffer.data());
  }
  state.counters["bytes"] = static_cast<double>(buffer.size());
}

template <class M>
void BM_Sign(benchmark::State& state, M msg) {
  const GraphAuth signer(bench_key(), "/actor0");
  for (auto _ : state) {
    signer.sign(msg, "/rollouts");
    benchmark::DoNotOptimize(msg.auth.tag.data());
  }
}

template <class M>
void BM_Check(benchmark::State& state, M msg) {
  const GraphAuth signer(bench_key(), "/actor0"), receiver(bench_key(), "/learner");
  RejectionCounter rejections("bench");
  // Signed ahead (one per check: each is taken once), in batches outside the timing.
  std::vector<M> batch(256, msg);
  size_t next = batch.size();
  for (auto _ : state) {
    if (next == batch.size()) {
      state.PauseTiming();
      for (M& m : batch) signer.sign(m, "/rollouts");
      next = 0;
      state.ResumeTiming();
    }
    if (!receiver.check(batch[next++], "/rollouts", rejections)) state.SkipWithError("refused");
  }
}

BENCHMARK_CAPTURE(BM_Serialize, rollout, hopper_chunk());
BENCHMARK_CAPTURE(BM_Sign, rollout, hopper_chunk());
BENCHMARK_CAPTURE(BM_Check, rollout, hopper_chunk());
BENCHMARK_CAPTURE(BM_Serialize, policy, hopper_policy());
BENCHMARK_CAPTURE(BM_Sign, policy, hopper_policy());
BENCHMARK_CAPTURE(BM_Check, policy, hopper_policy());
BENCHMARK_CAPTURE(BM_Serialize, perturb_request, perturb_request());
BENCHMARK_CAPTURE(BM_Sign, perturb_request, perturb_request());
BENCHMARK_CAPTURE(BM_Check, perturb_request, perturb_request());

}  // namespace

BENCHMARK_MAIN();
