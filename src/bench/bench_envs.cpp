// Environment stepping against raw physics, and the vectorized env on 1 vs 2 threads.
//
// BM_EnvStep: env.step() with uniform random actions, resetting when an episode ends.
// BM_RawMjStep: the same states and actions replayed on a copy of the model with bare mj_step
// (frame_skip calls per env step): a trajectory of the env under that policy is recorded first,
// then each iteration copies one recorded (qpos, qvel, ctrl) in and steps. The ratio of the two
// is the cost of the task logic (observation, reward, checks, resets) over physics.
// Each pair runs back to back so that machine noise hits both alike.

#include <benchmark/benchmark.h>
#include <mujoco/mujoco.h>

#include "sa_rl/common/rng.h"
#include "sa_rl/envs/env.h"
#include "sa_rl/envs/mujoco_env.h"
#include "sa_rl/envs/vector_env.h"

namespace {

using namespace sa_rl;

const char* const kTasks[] = {"Hopper-v3",   "Walker2d-v3",         "HalfCheetah-v3", "Ant-v3",
                              "Humanoid-v3", "InvertedPendulum-v2", "Reacher-v2"};

Eigen::VectorXd random_action(const envs::Env& env, Rng& rng) {
  const Eigen::VectorXd lo = env.action_low(), hi = env.action_high();
  Eigen::VectorXd a(lo.size());
  for (int i = 0; i < a.size(); ++i) a(i) = rng.uniform(lo(i), hi(i));
  return a;
}

struct Recording {
  std::vector<Eigen::VectorXd> qpos, qvel, ctrl;
};

Recording record(const std::string& task, int steps) {
  auto env = envs::make_env(task);
  auto& menv = dynamic_cast<envs::MujocoEnv&>(*env);
  Rng rng(0);
  Recording rec;
  uint64_t seed = 0;
  env->reset(seed++);
  for (int t = 0; t < steps; ++t) {
    const Eigen::VectorXd a = random_action(*env, rng);
    rec.qpos.push_back(menv.qpos());
    rec.qvel.push_back(menv.qvel());
    rec.ctrl.push_back(a);
    const envs::StepResult r = env->step(a);
    if (r.terminated || r.truncated) env->reset(seed++);
  }
  return rec;
}

void BM_EnvStep(benchmark::State& state) {
  auto env = envs::make_env(kTasks[state.range(0)]);
  state.SetLabel(env->name());
  // Actions drawn beforehand, so that only the env is timed.
  const Recording rec = record(kTasks[state.range(0)], 4000);
  uint64_t seed = 0;
  env->reset(seed++);
  size_t k = 0;
  for (auto _ : state) {
    const envs::StepResult r = env->step(rec.ctrl[k++ % rec.ctrl.size()]);
    if (r.terminated || r.truncated) env->reset(seed++);
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_RawMjStep(benchmark::State& state) {
  const std::string task = kTasks[state.range(0)];
  auto env = envs::make_env(task);
  const auto& menv = dynamic_cast<const envs::MujocoEnv&>(*env);
  const int frame_skip = static_cast<int>(std::lround(menv.dt() / menv.model()->opt.timestep));
  const Recording rec = record(task, 4000);
  mjModel* m = mj_copyModel(nullptr, menv.model());
  mjData* d = mj_makeData(m);
  state.SetLabel(task);
  size_t k = 0;
  for (auto _ : state) {
    const size_t i = k++ % rec.qpos.size();
    std::copy(rec.qpos[i].data(), rec.qpos[i].data() + m->nq, d->qpos);
    std::copy(rec.qvel[i].data(), rec.qvel[i].data() + m->nv, d->qvel);
    std::copy(rec.ctrl[i].data(), rec.ctrl[i].data() + m->nu, d->ctrl);
    for (int s = 0; s < frame_skip; ++s) mj_step(m, d);
  }
  mj_deleteData(d);
  mj_deleteModel(m);
  state.SetItemsProcessed(state.iterations());  // one item = one env step's worth of physics
}

void BM_VectorEnvStep(benchmark::State& state) {
  const int copies = static_cast<int>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  envs::VectorEnv venv("Hopper-v3", copies, 0, threads);
  venv.reset();
  Rng rng(0);
  Eigen::MatrixXd actions(venv.size(), venv.action_size());
  for (auto _ : state) {
    for (int i = 0; i < actions.size(); ++i) actions.data()[i] = rng.uniform(-1, 1);
    benchmark::DoNotOptimize(venv.step(actions).rewards.data());
  }
  state.SetItemsProcessed(state.iterations() * venv.size());
  state.SetLabel("Hopper-v3 x" + std::to_string(copies) + ", threads " + std::to_string(threads));
}

// Registered pairwise (raw, env) per task.
const bool kRegistered = [] {
  for (int i = 0; i < 7; ++i) {
    benchmark::RegisterBenchmark("BM_RawMjStep", BM_RawMjStep)->Arg(i)->ArgName("task");
    benchmark::RegisterBenchmark("BM_EnvStep", BM_EnvStep)->Arg(i)->ArgName("task");
  }
  return true;
}();
BENCHMARK(BM_VectorEnvStep)
    ->ArgNames({"copies", "threads"})
    ->Args({8, 1})
    ->Args({8, 2})
    ->Args({16, 1})
    ->Args({16, 2})
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
