#pragma once

// Finite-difference gradient checks for tape computations, in double precision.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <vector>

#include "sa_rl/common/rng.h"
#include "sa_rl/nn/network.h"
#include "sa_rl/nn/tape.h"

namespace sa_rl::test {

using nn::MatrixD;
using nn::Tape;
using nn::Var;

inline MatrixD random_matrix(Rng& rng, int rows, int cols, double lo = -1.0, double hi = 1.0) {
  MatrixD m(rows, cols);
  for (int i = 0; i < m.size(); ++i) m.data()[i] = rng.uniform(lo, hi);
  return m;
}

using TapeFunction = std::function<Var<double>(Tape<double>&, const std::vector<Var<double>>&)>;

// Reduces any output to a scalar with fixed random weights, so every output element's gradient
// path is exercised.
inline Var<double> project(Tape<double>& tape, Var<double> out, uint64_t seed) {
  if (out.rows() == 1 && out.cols() == 1) return out;
  Rng rng(seed);
  return sum(out * tape.constant(random_matrix(rng, out.rows(), out.cols())));
}

inline double evaluate(const TapeFunction& f, const std::vector<MatrixD>& inputs) {
  Tape<double> tape(false);
  std::vector<Var<double>> vars;
  for (const MatrixD& m : inputs) vars.push_back(tape.constant(m));
  return project(tape, f(tape, vars), 99).value()(0, 0);
}

// Compares the tape's gradients of f with respect to every input against central differences.
inline void expect_gradients_match(const TapeFunction& f, const std::vector<MatrixD>& inputs,
                                   double h = 1e-6, double tolerance = 1e-6) {
  Tape<double> tape;
  std::vector<Var<double>> vars;
  for (const MatrixD& m : inputs) vars.push_back(tape.variable(m));
  Var<double> out = project(tape, f(tape, vars), 99);
  tape.backward(out);
  for (size_t k = 0; k < inputs.size(); ++k) {
    const MatrixD analytic = tape.grad(vars[k]);
    std::vector<MatrixD> shifted = inputs;
    for (int i = 0; i < inputs[k].size(); ++i) {
      shifted[k].data()[i] = inputs[k].data()[i] + h;
      const double up = evaluate(f, shifted);
      shifted[k].data()[i] = inputs[k].data()[i] - h;
      const double down = evaluate(f, shifted);
      shifted[k].data()[i] = inputs[k].data()[i];
      const double numeric = (up - down) / (2 * h);
      const double a = analytic.data()[i];
      const double scale = std::max({1.0, std::abs(a), std::abs(numeric)});
      ASSERT_NEAR(a, numeric, tolerance * scale) << "input " << k << ", element " << i;
    }
  }
}

// `loss(net, grad)` returns a scalar of the network; with grad non-null it records on a tape
// and back-propagates into grad. Checks grad against central differences of the parameters.
using NetworkLoss = std::function<double(const nn::BasicNetwork<double>&, std::vector<double>*)>;

inline void expect_parameter_gradients_match(nn::BasicNetwork<double> net, const NetworkLoss& loss,
                                             double tolerance = 1e-6, double h = 1e-6) {
  std::vector<double> analytic(net.layout().total, 0.0);
  loss(net, &analytic);
  for (size_t i = 0; i < analytic.size(); ++i) {
    const double p = net.parameters()[i];
    net.parameters()[i] = p + h;
    const double up = loss(net, nullptr);
    net.parameters()[i] = p - h;
    const double down = loss(net, nullptr);
    net.parameters()[i] = p;
    const double numeric = (up - down) / (2 * h);
    ASSERT_NEAR(analytic[i], numeric, tolerance * std::max(1.0, std::abs(numeric)))
        << "parameter " << i;
  }
}

}  // namespace sa_rl::test
