// The LSTM layer (nn/lstm.h): its step against the formula on a 1-unit cell, gradients of a
// step (inputs and state) and of an unrolled sequence with resets (parameters, through time)
// against central differences, the tape-free step equal to the tape's, resets equal to a fresh
// start, and the JSON format.

#include <gtest/gtest.h>

#include <cmath>

#include "gradcheck.h"
#include "input_error.h"
#include "sa_rl/common/error.h"
#include "sa_rl/nn/lstm.h"

namespace sa_rl::nn {
namespace {

using test::expect_gradients_match;
using test::random_matrix;
using LstmD = BasicLstm<double>;

double sigmoid(double z) { return 1.0 / (1.0 + std::exp(-z)); }

TEST(Lstm, OneUnitStepIsTheFormula) {
  LstmD lstm(1, 1);
  // weight_ih (i, f, g, o), weight_hh, bias.
  lstm.set_parameters({0.5, -0.3, 0.8, 0.2, 0.1, 0.4, -0.6, 0.7, 0.05, -0.1, 0.2, 0.3});
  const double x = 0.9, h = -0.4, c = 0.6;
  const double i = sigmoid(0.5 * x + 0.1 * h + 0.05), f = sigmoid(-0.3 * x + 0.4 * h - 0.1);
  const double g = std::tanh(0.8 * x - 0.6 * h + 0.2), o = sigmoid(0.2 * x + 0.7 * h + 0.3);
  const double c1 = f * c + i * g, h1 = o * std::tanh(c1);
  LstmState<double> s{MatrixD::Constant(1, 1, h), MatrixD::Constant(1, 1, c)};
  lstm.predict_step(MatrixD::Constant(1, 1, x), s);
  EXPECT_NEAR(s.c(0, 0), c1, 1e-12);
  EXPECT_NEAR(s.h(0, 0), h1, 1e-12);
  Tape<double> t(false);
  const LstmVars<double> v =
      lstm.step(t, t.constant(MatrixD::Constant(1, 1, x)),
                {t.constant(MatrixD::Constant(1, 1, h)), t.constant(MatrixD::Constant(1, 1, c))});
  EXPECT_NEAR(v.h.value()(0, 0), h1, 1e-12);
  EXPECT_NEAR(v.c.value()(0, 0), c1, 1e-12);
}

TEST(Lstm, StepGradientsOfInputsAndState) {
  Rng rng(1);
  LstmD lstm(3, 4);
  lstm.initialize_uniform(rng);
  expect_gradients_match(
      [&](Tape<double>& t, const std::vector<Var<double>>& v) {
        const LstmVars<double> s = lstm.step(t, v[0], {v[1], v[2]});
        return s.h + s.c * 0.5;
      },
      {random_matrix(rng, 5, 3), random_matrix(rng, 5, 4), random_matrix(rng, 5, 4)});
}

// Back-propagation through time: a loss over every output of a 4-step sequence, one row reset
// before step 2, against central differences of each parameter.
TEST(Lstm, ParameterGradientsThroughTimeWithResets) {
  Rng rng(2);
  LstmD lstm(3, 4);
  lstm.initialize_uniform(rng);
  std::vector<MatrixD> xs;
  for (int t = 0; t < 4; ++t) xs.push_back(random_matrix(rng, 2, 3));
  const std::vector<std::vector<uint8_t>> resets = {{0, 0}, {0, 0}, {0, 1}, {0, 0}};
  const LstmState<double> initial{random_matrix(rng, 2, 4), random_matrix(rng, 2, 4)};
  std::vector<MatrixD> weights;
  for (int t = 0; t < 4; ++t) weights.push_back(random_matrix(rng, 2, 4));
  auto loss = [&](const LstmD& net, std::vector<double>* grad) {
    Tape<double> tape(grad != nullptr);
    const std::vector<Var<double>> hs = net.unroll(tape, xs, initial, resets, grad);
    Var<double> total = sum(hs[0] * tape.constant(weights[0]));
    for (size_t t = 1; t < hs.size(); ++t) total = total + sum(hs[t] * tape.constant(weights[t]));
    if (grad != nullptr) tape.backward(total);
    return total.value()(0, 0);
  };
  std::vector<double> analytic(lstm.layout().total, 0.0);
  loss(lstm, &analytic);
  const double h = 1e-6;
  for (size_t k = 0; k < analytic.size(); ++k) {
    LstmD up = lstm, down = lstm;
    up.parameters()[k] += h;
    down.parameters()[k] -= h;
    const double numeric = (loss(up, nullptr) - loss(down, nullptr)) / (2 * h);
    ASSERT_NEAR(analytic[k], numeric, 1e-6 * std::max(1.0, std::abs(numeric))) << "parameter " << k;
  }
}

TEST(Lstm, TapeFreeStepEqualsTheTapesAndResetsStartAfresh) {
  Rng rng(3);
  Lstm lstm(5, 8);
  lstm.initialize_uniform(rng);
  std::vector<Matrix> xs;
  for (int t = 0; t < 6; ++t) xs.push_back(random_matrix(rng, 3, 5).cast<float>());
  // Row 2's episode ends after step 2: it starts again from zeros at step 3.
  std::vector<std::vector<uint8_t>> resets(6, std::vector<uint8_t>(3, 0));
  resets[3][2] = 1;
  Tape<float> tape(false);
  LstmState<float> final;
  const std::vector<Var<float>> hs =
      lstm.unroll(tape, xs, LstmState<float>::zeros(3, 8), resets, nullptr, &final);
  LstmState<float> s = LstmState<float>::zeros(3, 8);
  for (int t = 0; t < 6; ++t) {
    s.reset_rows(resets[t]);
    const Matrix& h = lstm.predict_step(xs[t], s);
    EXPECT_LE((h - hs[t].value()).cwiseAbs().maxCoeff(), 1e-6f) << "step " << t;
  }
  EXPECT_LE((s.c - final.c).cwiseAbs().maxCoeff(), 1e-6f);
  // Row 2 from step 3 on is the sequence xs[3..5] of row 2 from the zero state.
  LstmState<float> fresh = LstmState<float>::zeros(1, 8);
  Matrix h;
  for (int t = 3; t < 6; ++t) h = lstm.predict_step(xs[t].row(2), fresh);
  EXPECT_LE((h.row(0) - hs[5].value().row(2)).cwiseAbs().maxCoeff(), 1e-6f);
  EXPECT_GT((hs[5].value().row(1) - hs[5].value().row(2)).cwiseAbs().maxCoeff(), 0.0f);
}

TEST(Lstm, JsonRoundTripAndRefusals) {
  Rng rng(4);
  Lstm lstm(4, 6);
  lstm.initialize_uniform(rng);
  const Lstm back = lstm_from_json(lstm_to_json(lstm));
  EXPECT_EQ(back.parameters(), lstm.parameters());
  EXPECT_EQ(back.input_size(), 4);
  EXPECT_EQ(back.hidden_size(), 6);
  nlohmann::json short_bias = lstm_to_json(lstm);
  short_bias["parameters"]["bias"].erase(0);
  EXPECT_NE(test::input_error_of([&] { lstm_from_json(short_bias); })
                .find("bias has 23 values, expected 24"),
            std::string::npos);
  nlohmann::json wrong_type = lstm_to_json(lstm);
  wrong_type["type"] = "gru";
  EXPECT_NE(test::input_error_of([&] { lstm_from_json(wrong_type); }).find("expected lstm"),
            std::string::npos);
  nlohmann::json missing = lstm_to_json(lstm);
  missing["parameters"].erase("weight_hh");
  EXPECT_NE(test::input_error_of([&] { lstm_from_json(missing); }).find("lstm:"),
            std::string::npos);
  EXPECT_THROW(Lstm(0, 3), std::invalid_argument);
}

}  // namespace
}  // namespace sa_rl::nn
