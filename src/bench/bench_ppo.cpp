// PPO's learner update for one iteration on the Hopper shapes (11 observations, 3 actions,
// [64, 64] tanh policy and value networks): 2048 samples, 10 epochs x 32 minibatches, single
// thread. The reference target is <= 0.05 s per iteration.

#include <benchmark/benchmark.h>

#include "sa_rl/algorithms/ppo.h"

namespace {

using namespace sa_rl;

void BM_PpoUpdate(benchmark::State& state) {
  algorithms::PpoConfig c;
  algorithms::PpoLearner learner(11, 3, c, 0);
  Rng rng(1);
  algorithms::PpoBatch b;
  b.observations = nn::Matrix(2048, 11);
  for (int i = 0; i < b.observations.size(); ++i)
    b.observations.data()[i] = static_cast<float>(rng.normal());
  b.actions = learner.policy().sample(b.observations, rng, &b.log_probs);
  b.values = learner.value_function().predict(b.observations);
  b.advantages = nn::Matrix(2048, 1);
  for (int i = 0; i < 2048; ++i) b.advantages(i, 0) = static_cast<float>(rng.normal());
  b.returns = b.values + b.advantages;
  for (auto _ : state) benchmark::DoNotOptimize(learner.update(b, 0.0).policy_loss);
  state.SetLabel("2048 samples, 10 x 32 minibatches, policy + value");
}

BENCHMARK(BM_PpoUpdate)->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
