// Bound propagation on the Hopper policy shape (11 -> 64 -> 64 -> 3, tanh), 2048 states,
// eps 0.075, single thread: bounds alone (certification) and bounds + parameter gradients
// (the convex-relaxation regularizer in training). alpha-CROWN (20 iterations, bounds alone) also
// reports its mean output width relative to CROWN's on the same states.

#include <benchmark/benchmark.h>

#include "sa_rl/bounds/bounds.h"

namespace {

using namespace sa_rl;
using bounds::Method;

struct Fixture {
  nn::Network net =
      nn::Network::mlp(11, {64, 64}, 3, nn::Activation::kTanh, nn::Activation::kIdentity);
  bounds::InputBox<float> box;
  explicit Fixture(int batch) {
    Rng rng(0);
    net.initialize_orthogonal(rng, std::sqrt(2.0), 0.01);
    nn::Matrix x(batch, 11);
    for (int i = 0; i < x.size(); ++i) x.data()[i] = static_cast<float>(rng.normal());
    box = bounds::linf_box<float>(x, 0.075f);
  }
};

const Method kMethods[] = {Method::kIbp, Method::kCrownIbp, Method::kCrown};

void BM_Bounds(benchmark::State& state) {
  const Method m = kMethods[state.range(0)];
  Fixture f(2048);
  for (auto _ : state) {
    nn::Tape<float> tape(false);
    const bounds::OutputBounds<float> b = bounds::compute_bounds(tape, f.net, f.box, m);
    benchmark::DoNotOptimize(b.upper.value().data());
  }
  state.SetLabel(bounds::to_string(m));
  state.SetItemsProcessed(state.iterations() * 2048);
}

void BM_BoundsWithGradient(benchmark::State& state) {
  const Method m = kMethods[state.range(0)];
  Fixture f(2048);
  std::vector<float> grad(f.net.layout().total, 0.0f);
  for (auto _ : state) {
    nn::Tape<float> tape;
    const bounds::OutputBounds<float> b =
        bounds::compute_bounds(tape, f.net, f.box, m, nullptr, &grad);
    tape.backward(sum(b.upper - b.lower));
    benchmark::DoNotOptimize(grad.data());
  }
  state.SetLabel(bounds::to_string(m));
  state.SetItemsProcessed(state.iterations() * 2048);
}

void BM_AlphaCrown(benchmark::State& state) {
  Fixture f(2048);
  bounds::AlphaCrownOptions options;
  options.iterations = static_cast<int>(state.range(0));
  nn::Tape<float> plain(false);
  const bounds::OutputBounds<float> crown =
      bounds::compute_bounds(plain, f.net, f.box, Method::kCrown);
  double width = 0;
  for (auto _ : state) {
    nn::Tape<float> tape(false);
    const bounds::OutputBounds<float> b =
        bounds::compute_bounds(tape, f.net, f.box, Method::kAlphaCrown, nullptr, nullptr, options);
    width = (b.upper.value() - b.lower.value()).mean();
    benchmark::DoNotOptimize(b.upper.value().data());
  }
  state.counters["width_vs_crown"] = width / (crown.upper.value() - crown.lower.value()).mean();
  state.SetLabel("alpha-crown");
  state.SetItemsProcessed(state.iterations() * 2048);
}

BENCHMARK(BM_Bounds)->Arg(0)->Arg(1)->Arg(2)->ArgName("method")->Unit(benchmark::kMillisecond);
BENCHMARK(BM_AlphaCrown)->Arg(20)->ArgName("iterations")->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BoundsWithGradient)
    ->Arg(0)
    ->Arg(1)
    ->Arg(2)
    ->ArgName("method")
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
