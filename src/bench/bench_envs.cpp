// Environment stepping against raw physics, and the vectorized env on 1 vs 2 threads.
//
// BM_EnvStep: env.step() with uniform random actions, resetting when an episode ends.
// BM_RawMjStep: the same model stepped with mj_step frame_skip times per env step, with the
// same action distribution and a reset (mj_resetData + mj_forward) every L steps, L being the
// env's mean episode length under that policy (measured once beforehand), so both visit similar
// states. Their ratio is the cost of the task logic over physics.

#include <benchmark/benchmark.h>
#include <mujoco/mujoco.h>

#include <map>

#include "sa_rl/common/rng.h"
#include "sa_rl/envs/env.h"
#include "sa_rl/envs/mujoco_env.h"
#include "sa_rl/envs/vector_env.h"

namespace {

using namespace sa_rl;

const char* const kTasks[] = {"Hopper-v3", "Walker2d-v3", "HalfCheetah-v3", "Ant-v3",
                              "Humanoid-v3", "InvertedPendulum-v2", "Reacher-v2"};

Eigen::VectorXd random_action(const envs::Env& env, Rng& rng) {
  const Eigen::VectorXd lo = env.action_low(), hi = env.action_high();
  Eigen::VectorXd a(lo.size());
  for (int i = 0; i < a.size(); ++i) a(i) = rng.uniform(lo(i), hi(i));
  return a;
}

double mean_episode_length(const std::string& task) {
  static std::map<std::string, double> cache;
  auto it = cache.find(task);
  if (it != cache.end()) return it->second;
  auto env = envs::make_env(task);
  Rng rng(1);
  long steps = 0;
  for (int k = 0; k < 20; ++k) {
    env->reset(k);
    for (;;) {
      ++steps;
      const envs::StepResult r = env->step(random_action(*env, rng));
      if (r.terminated || r.truncated) break;
    }
  }
  return cache[task] = steps / 20.0;
}

void BM_EnvStep(benchmark::State& state) {
  auto env = envs::make_env(kTasks[state.range(0)]);
  state.SetLabel(env->name());
  Rng rng(0);
  uint64_t seed = 0;
  env->reset(seed++);
  for (auto _ : state) {
    const envs::StepResult r = env->step(random_action(*env, rng));
    if (r.terminated || r.truncated) env->reset(seed++);
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_RawMjStep(benchmark::State& state) {
  const std::string task = kTasks[state.range(0)];
  auto env = envs::make_env(task);
  const auto& menv = dynamic_cast<const envs::MujocoEnv&>(*env);
  const int frame_skip = static_cast<int>(std::lround(menv.dt() / menv.model()->opt.timestep));
  const long period = std::max(1L, std::lround(mean_episode_length(task)));
  mjModel* m = mj_copyModel(nullptr, menv.model());
  mjData* d = mj_makeData(m);
  mj_forward(m, d);
  state.SetLabel(task);
  Rng rng(0);
  long k = 0;
  for (auto _ : state) {
    const Eigen::VectorXd a = random_action(*env, rng);
    for (int i = 0; i < m->nu; ++i) d->ctrl[i] = a(i);
    for (int s = 0; s < frame_skip; ++s) mj_step(m, d);
    if (++k % period == 0) {
      mj_resetData(m, d);
      mj_forward(m, d);
    }
  }
  mj_deleteData(d);
  mj_deleteModel(m);
  state.SetItemsProcessed(state.iterations());  // one item = one env step's worth of physics
}

void BM_VectorEnvStep(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  envs::VectorEnv venv("Hopper-v3", 8, 0, threads);
  venv.reset();
  Rng rng(0);
  Eigen::MatrixXd actions(venv.size(), venv.action_size());
  for (auto _ : state) {
    for (int i = 0; i < actions.size(); ++i) actions.data()[i] = rng.uniform(-1, 1);
    benchmark::DoNotOptimize(venv.step(actions).rewards.data());
  }
  state.SetItemsProcessed(state.iterations() * venv.size());
  state.SetLabel("Hopper-v3 x8, threads " + std::to_string(threads));
}

void Tasks(benchmark::internal::Benchmark* b) {
  for (int i = 0; i < 7; ++i) b->Arg(i);
  b->ArgName("task");
}

BENCHMARK(BM_RawMjStep)->Apply(Tasks);
BENCHMARK(BM_EnvStep)->Apply(Tasks);
BENCHMARK(BM_VectorEnvStep)->Arg(1)->Arg(2)->ArgName("threads")->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
