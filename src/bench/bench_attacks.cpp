// The attacks' cost per perturb call on a Hopper-sized PPO victim (11 observations, 64-64 tanh,
// 3 actions), for one state (an actor's call per step) and a batch of 10 (an evaluation's 10
// env copies, one batched call per step): each registered continuous-action attack, and the
// victim's forward pass, the least any attack must spend, which `./sarl bench` divides by.
// The learned attacks run their adversary's network once (SA-RL) or the director's once and
// the victim's forward twice and backward once (PA-AD); the searches (MAD, critic, RS) run
// SGLD's 10 steps.

#include <benchmark/benchmark.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "sa_rl/attacks/attack.h"
#include "sa_rl/nn/network.h"

namespace {

using namespace sa_rl;

const std::vector<std::string> kAttacks = {"random", "critic", "mad",    "rs",
                                           "rs_mad", "optimal", "paad"};

nn::Network tanh_mlp(int in, int out, Rng& rng, double output_gain) {
  nn::Network n =
      nn::Network::mlp(in, {64, 64}, out, nn::Activation::kTanh, nn::Activation::kIdentity);
  n.initialize_orthogonal(rng, std::sqrt(2.0), output_gain);
  return n;
}

struct HopperVictim {
  HopperVictim() {
    Rng rng(1);
    mean = tanh_mlp(11, 3, rng, 0.01);
    value = tanh_mlp(11, 1, rng, 1.0);
    rs_critic = tanh_mlp(14, 1, rng, 1.0);
    adversary = tanh_mlp(11, 11, rng, 0.01);
    director = tanh_mlp(11, 3, rng, 0.01);
    victim.policy_mean = &mean;
    victim.log_std = {-0.5f, -0.5f, -0.5f};
    victim.value = &value;
    victim.rs_critic = &rs_critic;
    victim.adversary = &adversary;
    victim.director = &director;
    victim.clip = std::make_pair(-10.0f, 10.0f);
  }
  nn::Network mean, value, rs_critic, adversary, director;
  attacks::Victim victim;
};

nn::Matrix states(int batch) {
  Rng rng(2);
  nn::Matrix x(batch, 11);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = static_cast<float>(rng.normal());
  return x;
}

void BM_Attack(benchmark::State& state) {
  const std::string& name = kAttacks[static_cast<size_t>(state.range(0))];
  const int batch = static_cast<int>(state.range(1));
  static const HopperVictim v;
  const std::unique_ptr<attacks::Attack> attack = attacks::make_attack(name);
  const nn::Matrix x = states(batch);
  Rng rng(3);
  for (auto _ : state) {
    const attacks::BudgetedPerturbation p =
        attacks::perturb_within_budget(*attack, x, 0.075, v.victim, rng);
    benchmark::DoNotOptimize(p.observations.data());
  }
  state.SetLabel(name + " on " + std::to_string(batch) + " state(s)");
}
BENCHMARK(BM_Attack)
    ->ArgNames({"attack", "batch"})
    ->ArgsProduct({benchmark::CreateDenseRange(0, static_cast<int>(kAttacks.size()) - 1, 1),
                   {1, 10}})
    ->Unit(benchmark::kMicrosecond);

// The victim's forward pass on the same states: what acting costs without an attack.
void BM_VictimForward(benchmark::State& state) {
  const int batch = static_cast<int>(state.range(0));
  static const HopperVictim v;
  const nn::Matrix x = states(batch);
  for (auto _ : state) {
    const nn::Matrix a = v.mean.predict(x);
    benchmark::DoNotOptimize(a.data());
  }
}
BENCHMARK(BM_VictimForward)->ArgName("batch")->Arg(1)->Arg(10)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
