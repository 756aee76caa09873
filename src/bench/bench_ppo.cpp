// PPO's learner update for one iteration on the Hopper shapes (11 observations, 3 actions,
// [64, 64] tanh policy and value networks): 2048 samples, 10 epochs x 32 minibatches, single
// thread. The reference target is <= 0.05 s per iteration.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <string>

#include "sa_rl/algorithms/collectors.h"
#include "sa_rl/algorithms/ppo.h"
#include "sa_rl/algorithms/recurrent_ppo.h"
#include "sa_rl/envs/vector_env.h"

namespace {

using namespace sa_rl;

// state.range(0): 0 PPO, 1 SA-PPO (SGLD), 2 SA-PPO (convex, CROWN part on: progress 0.3),
// 3 SA-PPO (convex after the ramp: IBP only).
void BM_PpoUpdate(benchmark::State& state) {
  algorithms::PpoConfig c;
  double progress = 0.3;
  switch (state.range(0)) {
    case 1:
      c.regularizer = algorithms::Regularizer::kSgld;
      break;
    case 2:
      c.regularizer = algorithms::Regularizer::kConvex;
      break;
    case 3:
      c.regularizer = algorithms::Regularizer::kConvex;
      progress = 0.9;
      break;
    default:
      break;
  }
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
  double regularizer_seconds = 0;
  for (auto _ : state) {
    const algorithms::PpoStats st = learner.update(b, progress, 0.0);
    regularizer_seconds += st.regularizer_seconds;
    benchmark::DoNotOptimize(st.policy_loss);
  }
  state.counters["regularizer_share"] = benchmark::Counter(
      regularizer_seconds, benchmark::Counter::kIsRate);  // seconds per second of update
  static const char* const labels[] = {"PPO", "SA-PPO SGLD (10 steps)",
                                       "SA-PPO convex (IBP + CROWN-IBP mix)",
                                       "SA-PPO convex after the ramp (IBP)"};
  state.SetLabel(std::string(labels[state.range(0)]) +
                 ", 2048 samples, 10 x 32 minibatches, policy + value");
}

BENCHMARK(BM_PpoUpdate)
    ->ArgName("algorithm")
    ->DenseRange(0, 3)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);

// The update of an LSTM policy and value (the ATLA reference's LSTM agents: embedding 64, LSTM
// 64, history 100) on the same 2048 Hopper-shaped samples as 4 copies x 512 steps with an
// episode start every 200 steps of each copy: 10 full-batch epochs of policy and value.
// range(0): 0 plain, 1 with the SA regularizer (SGLD, 2 steps: the reference's
// atla_lstm_sappo setting), beside BM_PpoUpdate's MLP PPO and SA-PPO.
void BM_PpoSequenceUpdate(benchmark::State& state) {
  algorithms::PpoConfig c;
  c.regularizer = state.range(0) == 1 ? algorithms::Regularizer::kSgld : algorithms::Regularizer::kNone;
  c.sgld_steps = 2;
  c.robust_eps_ramp = 0;
  algorithms::PpoSequenceLearner learner(11, 3, c, 100, 0);
  Rng rng(1);
  const int copies = 4, steps = 512, n = copies * steps;
  std::vector<int> stream(n);
  std::vector<uint8_t> start(n, 0);
  for (int r = 0; r < n; ++r) {
    stream[static_cast<size_t>(r)] = r % copies;
    start[static_cast<size_t>(r)] = (r / copies) % 200 == 0;
  }
  algorithms::SequenceBatch b;
  b.sequences = algorithms::Sequences(stream, start);
  b.steps.observations = nn::Matrix(n, 11);
  for (int i = 0; i < b.steps.observations.size(); ++i)
    b.steps.observations.data()[i] = static_cast<float>(rng.normal());
  b.steps.actions = nn::Matrix(n, 3);
  for (int i = 0; i < b.steps.actions.size(); ++i)
    b.steps.actions.data()[i] = static_cast<float>(rng.normal());
  b.steps.log_probs = nn::Matrix::Constant(n, 1, -4.0f);
  b.steps.values = nn::Matrix::Zero(n, 1);
  b.steps.advantages = nn::Matrix(n, 1);
  for (int i = 0; i < n; ++i) b.steps.advantages(i, 0) = static_cast<float>(rng.normal());
  b.steps.returns = b.steps.advantages;
  b.policy_state = nn::LstmState<float>::zeros(b.sequences.count(), 64);
  b.value_state = b.policy_state;
  double regularizer_seconds = 0;
  for (auto _ : state) {
    const algorithms::PpoStats st = learner.update(b, 0.3, 0.0);
    regularizer_seconds += st.regularizer_seconds;
    benchmark::DoNotOptimize(st.policy_loss);
  }
  state.counters["regularizer_share"] =
      benchmark::Counter(regularizer_seconds, benchmark::Counter::kIsRate);
  state.SetLabel(std::string(state.range(0) == 1 ? "LSTM SA-PPO SGLD (2 steps)" : "LSTM PPO") +
                 ", 2048 samples in " + std::to_string(b.sequences.count()) +
                 " sequences, history 100, 10 full-batch epochs, policy + value");
}

BENCHMARK(BM_PpoSequenceUpdate)
    ->ArgName("algorithm")
    ->DenseRange(0, 1)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);

// The loop the training graph distributes, in one process: an actor's work (4 copies of
// Hopper-v3, 512 steps each in chunks of 64) and the learner's (observation filter, reward
// scaling, GAE, the PPO update) for one 2048-step iteration. `./sarl bench` compares the
// graph's env steps/s with this one's (scripts/bench_graph.py).
void BM_PpoCoreLoop(benchmark::State& state) {
  algorithms::PpoConfig c;
  envs::VectorEnv env("Hopper-v3", 4, 0, 1);
  nn::ObservationFilter actor_filter(env.observation_size(), c.observation_clip);
  nn::ObservationFilter learner_filter(env.observation_size(), c.observation_clip);
  algorithms::RolloutCollector collector(env, actor_filter, c.reward_clip);
  algorithms::PpoLearner learner(env.observation_size(), env.action_size(), c, 0);
  algorithms::RewardScaler scaler(c.gamma);
  Rng rng(1);
  int iteration = 0;
  for (auto _ : state) {
    std::vector<algorithms::StepChunk> chunks;
    for (int left = 512; left > 0; left -= 64)
      chunks.push_back(
          collector.collect_steps(learner.policy(), learner.value_function(), 64, rng));
    const algorithms::PpoBatch batch =
        algorithms::learner_batch(chunks, 0, learner_filter, scaler, c);
    benchmark::DoNotOptimize(
        learner.update(batch, std::min(0.99, iteration++ / 976.0)).policy_loss);
  }
  state.counters["env_steps_per_second"] = benchmark::Counter(
      2048.0 * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.SetLabel("Hopper-v3, 4 copies, 2048 steps + update per iteration, one thread");
}

BENCHMARK(BM_PpoCoreLoop)->Unit(benchmark::kMillisecond)->MinTime(3.0);

}  // namespace

BENCHMARK_MAIN();
