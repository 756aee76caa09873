// MinAtar and DQN: env steps/s of each game (random full-set actions, sticky 0.1, resets
// included; MinAtar's Python reference runs ~1e4-1e5 steps/s), and DQN's update on MinAtar's
// network (Freeway's 7x10x10 input, 3 actions, the dueling head, batch 32, one thread) against
// the forward + backward pass it contains; SA-DQN's convex (mid-ramp: IBP + CROWN-IBP; after:
// IBP) and PGD (5 steps) updates against DQN's. Prioritized sampling from a full 100k buffer
// with its priority update, per batch. The pgd attack per perturb call.

#include <benchmark/benchmark.h>

#include "sa_rl/algorithms/dqn.h"
#include "sa_rl/algorithms/prioritized_replay.h"
#include "sa_rl/attacks/attack.h"
#include "sa_rl/envs/minatar.h"

namespace {

using namespace sa_rl;
using algorithms::DqnConfig;

void BM_MinAtarStep(benchmark::State& state) {
  const std::string game = envs::minatar::game_names()[state.range(0)];
  envs::minatar::MinAtarEnv env(game, false, envs::EnvOptions());
  Rng rng(0);
  uint64_t seed = 0;
  env.reset(seed++);
  Eigen::VectorXd a(1);
  for (auto _ : state) {
    a(0) = static_cast<double>(rng.uniform_int(6));
    const envs::StepResult r = env.step(a);
    if (r.terminated || r.truncated) env.reset(seed++);
    benchmark::DoNotOptimize(r.reward);
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel("MinAtar/" + game + "-v0");
}
BENCHMARK(BM_MinAtarStep)->DenseRange(0, 4);

constexpr int kBatch = 32;
const envs::ImageShape kShape{7, 10, 10};

algorithms::TransitionBatch random_batch(Rng& rng) {
  algorithms::TransitionBatch b;
  b.states.resize(kBatch, 700);
  b.next_states.resize(kBatch, 700);
  for (Eigen::Index i = 0; i < b.states.size(); ++i) {
    b.states.data()[i] = rng.uniform() < 0.1 ? 1.0f : 0.0f;
    b.next_states.data()[i] = rng.uniform() < 0.1 ? 1.0f : 0.0f;
  }
  b.actions.resize(kBatch, 1);
  for (int i = 0; i < kBatch; ++i) b.actions(i, 0) = static_cast<float>(rng.uniform_int(3));
  b.rewards = nn::Matrix::Zero(kBatch, 1);
  b.done = nn::Matrix::Zero(kBatch, 1);
  return b;
}

DqnConfig config_for(int variant) {
  DqnConfig c;
  c.eps_start_steps = 1000000;
  c.eps_ramp_steps = 1000000;
  if (variant == 1 || variant == 2) c.regularizer = DqnConfig::Regularizer::kConvex;
  if (variant == 3) c.regularizer = DqnConfig::Regularizer::kPgd;
  c.robust_eps = 0.1;
  return c;
}

// range(0): 0 DQN, 1 SA-DQN convex mid-ramp, 2 convex after the ramp (IBP), 3 SA-DQN PGD;
// range(1): update_threads (wall time is what counts with 2: see UseRealTime).
void BM_DqnUpdate(benchmark::State& state) {
  const int variant = static_cast<int>(state.range(0));
  DqnConfig config = config_for(variant);
  config.update_threads = static_cast<int>(state.range(1));
  algorithms::DqnLearner learner(kShape, 700, 3, config, 0);
  Rng rng(1);
  const algorithms::TransitionBatch b = random_batch(rng);
  const nn::Matrix weights = nn::Matrix::Ones(kBatch, 1);
  const int64_t steps = variant == 1 ? 1400000 : 3000000;
  for (auto _ : state) {
    const algorithms::DqnStats s = learner.update(b, weights, steps);
    benchmark::DoNotOptimize(s.td_loss);
  }
  static const char* const labels[] = {"DQN", "SA-DQN convex (IBP + CROWN-IBP mix)",
                                       "SA-DQN convex after the ramp (IBP)",
                                       "SA-DQN PGD (5 steps)"};
  state.SetLabel(std::string(labels[variant]) + ", batch 32, 7x10x10, 3 actions, " +
                 std::to_string(config.update_threads) + " thread(s)");
}
BENCHMARK(BM_DqnUpdate)
    ->ArgsProduct({{0, 1, 2, 3}, {1, 2}})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// The passes one DQN update contains: the target's forward on s', the online forward +
// backward on s.
void BM_DqnPasses(benchmark::State& state) {
  Rng rng(2);
  const DqnConfig c = config_for(0);
  const nn::Network q = algorithms::make_q_network(kShape, 3, c, rng);
  const algorithms::TransitionBatch b = random_batch(rng);
  std::vector<float> grad(q.layout().total);
  for (auto _ : state) {
    const nn::Matrix next = q.predict(b.next_states);
    benchmark::DoNotOptimize(next.data());
    std::fill(grad.begin(), grad.end(), 0.0f);
    nn::Tape<float> t;
    nn::Var<float> out = nn::sum(q.forward(t, t.constant(b.states), &grad));
    t.backward(out);
    benchmark::DoNotOptimize(grad.data());
  }
  state.SetLabel("target forward + forward/backward, batch 32");
}
BENCHMARK(BM_DqnPasses)->Unit(benchmark::kMillisecond);

// The same passes without the conv layer (its 1024 features as the input): the conv's share.
void BM_DqnPassesDenseOnly(benchmark::State& state) {
  Rng rng(2);
  nn::Network q(1024);
  q.dense(256, nn::Activation::kRelu).dense(3, nn::Activation::kIdentity);
  q.initialize_uniform(rng);
  nn::Matrix x(kBatch, 1024), next(kBatch, 1024);
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    x.data()[i] = static_cast<float>(rng.uniform());
    next.data()[i] = static_cast<float>(rng.uniform());
  }
  std::vector<float> grad(q.layout().total);
  for (auto _ : state) {
    const nn::Matrix n = q.predict(next);
    benchmark::DoNotOptimize(n.data());
    std::fill(grad.begin(), grad.end(), 0.0f);
    nn::Tape<float> t;
    nn::Var<float> out = nn::sum(q.forward(t, t.constant(x), &grad));
    t.backward(out);
    benchmark::DoNotOptimize(grad.data());
  }
  state.SetLabel("the dense layers alone, batch 32");
}
BENCHMARK(BM_DqnPassesDenseOnly)->Unit(benchmark::kMillisecond);

void BM_PrioritizedSample(benchmark::State& state) {
  algorithms::PrioritizedSampler s(100000, 0.5);
  Rng rng(3);
  for (int i = 0; i < 100000; ++i) s.on_insert(i);
  std::vector<double> p(kBatch);
  for (auto _ : state) {
    const std::vector<int64_t> slots = s.sample(kBatch, 100000, rng);
    const std::vector<float> w = s.weights(slots, 0.7, 100000);
    for (double& x : p) x = rng.uniform() + 1e-5;
    s.update(slots, p);
    benchmark::DoNotOptimize(w.data());
  }
  state.SetLabel("sample 32 + weights + priority update, 100k slots");
}
BENCHMARK(BM_PrioritizedSample)->Unit(benchmark::kMicrosecond);

// The pgd attack as the adversary runs it per perturb call (one state; PGD-10 and PGD-50 of the
// sweep) and on a batch of 32, on MinAtar's Q network (7x10x10, 3 actions), eps 0.1.
void BM_PgdAttack(benchmark::State& state) {
  const int batch = static_cast<int>(state.range(0)), steps = static_cast<int>(state.range(1));
  Rng rng(3);
  const nn::Network q = algorithms::make_q_network(kShape, 3, DqnConfig{}, rng);
  nn::Matrix x(batch, 700);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = rng.uniform() < 0.1 ? 1.0f : 0.0f;
  attacks::Victim victim;
  victim.q_policy = &q;
  victim.clip = std::make_pair(0.0f, 1.0f);
  attacks::AttackOptions options;
  options.pgd_steps = steps;
  const std::unique_ptr<attacks::Attack> attack = attacks::make_attack("pgd", options);
  for (auto _ : state) {
    const attacks::BudgetedPerturbation p =
        attacks::perturb_within_budget(*attack, x, 0.1, victim, rng);
    benchmark::DoNotOptimize(p.observations.data());
  }
  state.SetLabel("PGD-" + std::to_string(steps) + " on " + std::to_string(batch) + " state(s)");
}
BENCHMARK(BM_PgdAttack)
    ->Args({1, 10})
    ->Args({1, 50})
    ->Args({32, 10})
    ->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
