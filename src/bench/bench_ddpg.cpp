// DDPG's update on the Hopper shapes (11 observations, 3 actions, [400, 300] actor and critic),
// batch 64, single thread, against the forward and backward passes it contains (the target
// networks' forwards, the critic's forward + backward, the actor's forward + the critic's
// forward + backward through both): the update's overhead is what it adds to those passes
// (Adam, soft targets, batching). SA-DDPG adds the regularizer: SGLD's 5 steps, or the convex
// bound (during the ramp: IBP + CROWN-IBP; after it: IBP alone). BM_DdpgUpdateThreads: the same
// updates with the actor's step sharded over update_threads threads, 1 against 2.

#include <benchmark/benchmark.h>

#include <string>

#include "sa_rl/algorithms/ddpg.h"
#include "sa_rl/nn/losses.h"

namespace {

using namespace sa_rl;
using algorithms::DdpgConfig;

constexpr int kObs = 11, kAct = 3, kBatch = 64;

algorithms::ReplayBuffer filled_buffer(Rng& rng) {
  algorithms::ReplayBuffer buffer(20000, kObs, kAct);
  float s[kObs], a[kAct], next[kObs];
  for (int k = 0; k < 20000; ++k) {
    for (float& v : s) v = static_cast<float>(rng.normal());
    for (float& v : next) v = static_cast<float>(rng.normal());
    for (float& v : a) v = static_cast<float>(rng.uniform(-1, 1));
    buffer.add(s, a, static_cast<float>(rng.normal()), next, k % 100 == 0);
  }
  return buffer;
}

DdpgConfig config_for(int variant) {
  DdpgConfig c;
  if (variant > 0) {
    c.regularizer =
        variant == 1 ? DdpgConfig::Regularizer::kSgld : DdpgConfig::Regularizer::kConvex;
    c.robust_eps = 0.075;
    c.kappa = 1000;
    c.state_std.assign(kObs, 0.5f);
  }
  return c;
}

// Env steps at which the update runs: variant 2 mid-ramp (CROWN part on), 3 after the ramp.
int64_t steps_for(int variant) { return variant == 3 ? 1800000 : 1250000; }

// Updates of a learner with config `c` at the env steps of `variant`, for as long as `state` runs.
void run_updates(benchmark::State& state, const DdpgConfig& c, int variant) {
  algorithms::DdpgLearner learner(kObs, kAct, c, 0);
  Rng rng(1);
  const algorithms::ReplayBuffer buffer = filled_buffer(rng);
  for (auto _ : state) {
    const algorithms::DdpgStats st = learner.update(buffer.sample(kBatch, rng), steps_for(variant));
    benchmark::DoNotOptimize(st.critic_loss);
  }
}

// range(0): 0 DDPG, 1 SA-DDPG SGLD, 2 SA-DDPG convex in the ramp, 3 convex after the ramp.
void BM_DdpgUpdate(benchmark::State& state) {
  const int variant = static_cast<int>(state.range(0));
  run_updates(state, config_for(variant), variant);
  static const char* const labels[] = {"DDPG", "SA-DDPG SGLD (5 steps)",
                                       "SA-DDPG convex (IBP + CROWN-IBP mix)",
                                       "SA-DDPG convex after the ramp (IBP)"};
  state.SetLabel(std::string(labels[variant]) + ", batch 64, Hopper shapes");
}
BENCHMARK(BM_DdpgUpdate)->DenseRange(0, 3)->Unit(benchmark::kMillisecond);

// The same updates with the actor's step in update_threads shards (range(1)): wall time is what
// counts (UseRealTime), on this machine's 2 cores.
void BM_DdpgUpdateThreads(benchmark::State& state) {
  const int variant = static_cast<int>(state.range(0));
  DdpgConfig c = config_for(variant);
  c.update_threads = static_cast<int>(state.range(1));
  run_updates(state, c, variant);
  state.SetLabel("variant " + std::to_string(variant) + ", " + std::to_string(c.update_threads) +
                 " thread(s)");
}
BENCHMARK(BM_DdpgUpdateThreads)
    ->ArgsProduct({{0, 1, 2}, {1, 2}})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// The passes one DDPG update contains, without the optimizer, the targets' moves and sampling.
void BM_DdpgPasses(benchmark::State& state) {
  const DdpgConfig c = config_for(0);
  Rng rng(2);
  const nn::Network actor = algorithms::make_ddpg_actor(kObs, kAct, c, rng);
  const nn::Network critic = algorithms::make_ddpg_critic(kObs, kAct, c, rng);
  const algorithms::ReplayBuffer buffer = filled_buffer(rng);
  const algorithms::TransitionBatch b = buffer.sample(kBatch, rng);
  std::vector<float> actor_grad(actor.layout().total), critic_grad(critic.layout().total);
  nn::Matrix sa(kBatch, kObs + kAct), next(kBatch, kObs + kAct);
  sa << b.states, b.actions;
  for (auto _ : state) {
    next << b.next_states, actor.predict(b.next_states);
    const nn::Matrix target = b.rewards + 0.99f * critic.predict(next);
    {
      nn::Tape<float> t;
      nn::Var<float> q = critic.forward(t, t.constant(sa), &critic_grad);
      t.backward(nn::mse_loss(q, target));
    }
    {
      nn::Tape<float> t;
      nn::Var<float> s = t.constant(b.states);
      nn::Var<float> q = critic.forward(t, nn::concat_cols(s, actor.forward(t, s, &actor_grad)));
      t.backward(nn::ddpg_actor_loss(q));
    }
    benchmark::DoNotOptimize(actor_grad.data());
  }
  state.SetLabel("target forwards, critic fwd+bwd, actor+critic fwd+bwd; batch 64");
}
BENCHMARK(BM_DdpgPasses)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
