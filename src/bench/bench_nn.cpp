// Forward and forward+backward for the policy shapes of the paper, through the tape, next to the
// same forward written directly in Eigen (the floor: the ratio is the tape's overhead).

#include <benchmark/benchmark.h>

#include "sa_rl/nn/network.h"

namespace {

using sa_rl::Rng;
using sa_rl::nn::Activation;
using sa_rl::nn::Matrix;
using sa_rl::nn::Network;
using sa_rl::nn::Tape;
using sa_rl::nn::Var;

struct Shape {
  int in;
  std::vector<int> hidden;
  int out;
  Activation act;
};

// 0: PPO policy on Hopper (11 -> 64 -> 64 -> 3, tanh); 1: DDPG actor on Ant (111 -> 400 -> 300 ->
// 8, relu).
const Shape kShapes[] = {{11, {64, 64}, 3, Activation::kTanh},
                         {111, {400, 300}, 8, Activation::kRelu}};

struct Fixture {
  Network net;
  Matrix x;
  Fixture(int shape, int batch) {
    const Shape& s = kShapes[shape];
    net = Network::mlp(s.in, s.hidden, s.out, s.act, Activation::kIdentity);
    Rng rng(0);
    net.initialize_orthogonal(rng, 1.0, 0.01);
    x = Matrix::Random(batch, s.in);
  }
};

void set_counters(benchmark::State& state, int batch) {
  state.SetItemsProcessed(state.iterations() * batch);
  state.counters["batch"] = batch;
}

void BM_Forward(benchmark::State& state) {
  Fixture f(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  for (auto _ : state) benchmark::DoNotOptimize(f.net.predict(f.x).data());
  set_counters(state, static_cast<int>(state.range(1)));
}

void BM_ForwardBackward(benchmark::State& state) {
  Fixture f(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  std::vector<float> grad(f.net.layout().total, 0.0f);
  for (auto _ : state) {
    Tape<float> tape;
    Var<float> x = tape.variable(f.x);  // input gradients too, as attacks need
    Var<float> loss = sum(square(f.net.forward(tape, x, &grad)));
    tape.backward(loss);
    benchmark::DoNotOptimize(grad.data());
  }
  set_counters(state, static_cast<int>(state.range(1)));
}

// The same forward pass with no tape: preallocated Eigen products only.
void BM_ForwardRawEigen(benchmark::State& state) {
  Fixture f(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  const Shape& s = kShapes[state.range(0)];
  std::vector<Matrix> w, b, h;
  const auto& t = f.net.layout().tensors;
  for (size_t i = 0; i < t.size(); i += 2) {
    w.push_back(Eigen::Map<const Matrix>(f.net.parameters().data() + t[i].offset, t[i].shape[0],
                                         t[i].shape[1]));
    b.push_back(Eigen::Map<const Matrix>(f.net.parameters().data() + t[i + 1].offset, 1,
                                         t[i + 1].shape[0]));
    h.emplace_back(f.x.rows(), t[i].shape[0]);
  }
  for (auto _ : state) {
    const Matrix* in = &f.x;
    for (size_t l = 0; l < w.size(); ++l) {
      h[l].noalias() = *in * w[l].transpose();
      h[l].rowwise() += b[l].row(0);
      if (l + 1 < w.size()) {
        if (s.act == Activation::kTanh) {
          h[l] = h[l].array().tanh();
        } else {
          h[l] = h[l].cwiseMax(0.0f);
        }
      }
      in = &h[l];
    }
    benchmark::DoNotOptimize(h.back().data());
  }
  set_counters(state, static_cast<int>(state.range(1)));
}

void Shapes(benchmark::internal::Benchmark* b) {
  b->ArgNames({"shape", "batch"});
  b->Args({0, 64})->Args({0, 2048})->Args({1, 128});
}

BENCHMARK(BM_ForwardRawEigen)->Apply(Shapes);
BENCHMARK(BM_Forward)->Apply(Shapes);
BENCHMARK(BM_ForwardBackward)->Apply(Shapes);

}  // namespace

BENCHMARK_MAIN();
