#include <gtest/gtest.h>

#include "gradcheck.h"
#include "sa_rl/nn/tape.h"

namespace sa_rl::nn {
namespace {

using test::expect_gradients_match;
using test::random_matrix;
using V = Var<double>;
using Vars = std::vector<V>;

// Values away from kinks (|x| >= 0.05) so that central differences do not straddle one.
MatrixD away_from_zero(Rng& rng, int rows, int cols) {
  MatrixD m = random_matrix(rng, rows, cols);
  for (int i = 0; i < m.size(); ++i) {
    double& x = m.data()[i];
    if (std::abs(x) < 0.05) x = x < 0 ? x - 0.05 : x + 0.05;
  }
  return m;
}

TEST(Tape, BroadcastingArithmeticGradients) {
  Rng rng(1);
  const std::vector<std::pair<int, int>> shapes = {{4, 3}, {1, 3}, {4, 1}, {1, 1}};
  for (auto [r, c] : shapes) {
    const MatrixD a = random_matrix(rng, 4, 3);
    const MatrixD b = random_matrix(rng, r, c, 0.5, 1.5);  // away from 0 for division
    expect_gradients_match([](Tape<double>&, const Vars& v) { return v[0] + v[1]; }, {a, b});
    expect_gradients_match([](Tape<double>&, const Vars& v) { return v[0] - v[1]; }, {a, b});
    expect_gradients_match([](Tape<double>&, const Vars& v) { return v[1] - v[0]; }, {a, b});
    expect_gradients_match([](Tape<double>&, const Vars& v) { return v[0] * v[1]; }, {a, b});
    expect_gradients_match([](Tape<double>&, const Vars& v) { return v[1] * v[0]; }, {a, b});
    expect_gradients_match([](Tape<double>&, const Vars& v) { return v[0] / v[1]; }, {a, b});
    expect_gradients_match([](Tape<double>&, const Vars& v) { return v[1] / (v[0] + 3.0); },
                           {a, b});
  }
}

TEST(Tape, ScalarArithmeticGradients) {
  Rng rng(2);
  const MatrixD a = random_matrix(rng, 3, 5);
  expect_gradients_match([](Tape<double>&, const Vars& v) { return -v[0]; }, {a});
  expect_gradients_match([](Tape<double>&, const Vars& v) { return v[0] * 2.5 + 1.0; }, {a});
  expect_gradients_match([](Tape<double>&, const Vars& v) { return 3.0 - v[0]; }, {a});
  expect_gradients_match([](Tape<double>&, const Vars& v) { return 0.5 * v[0] - 2.0; }, {a});
}

TEST(Tape, MatmulAndLinearGradients) {
  Rng rng(3);
  const MatrixD x = random_matrix(rng, 5, 4), w = random_matrix(rng, 3, 4),
                b = random_matrix(rng, 1, 3), m = random_matrix(rng, 4, 2);
  expect_gradients_match([](Tape<double>&, const Vars& v) { return matmul(v[0], v[1]); }, {x, m});
  expect_gradients_match([](Tape<double>&, const Vars& v) { return linear(v[0], v[1], v[2]); },
                         {x, w, b});
  // linear(x, w, b) == x w^T + b
  Tape<double> t(false);
  const MatrixD y = linear(t.constant(x), t.constant(w), t.constant(b)).value();
  const MatrixD expected = (x * w.transpose()).rowwise() + b.row(0);
  EXPECT_LT((y - expected).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Tape, ActivationGradients) {
  Rng rng(4);
  const MatrixD a = away_from_zero(rng, 4, 6);
  expect_gradients_match([](Tape<double>&, const Vars& v) { return tanh(v[0]); }, {a});
  expect_gradients_match([](Tape<double>&, const Vars& v) { return relu(v[0]); }, {a});
  expect_gradients_match([](Tape<double>&, const Vars& v) { return exp(v[0]); }, {a});
  expect_gradients_match([](Tape<double>&, const Vars& v) { return log(v[0] * v[0] + 0.5); }, {a});
  expect_gradients_match([](Tape<double>&, const Vars& v) { return square(v[0]); }, {a});
  expect_gradients_match([](Tape<double>&, const Vars& v) { return abs(v[0]); }, {a});
  // clamp at +-0.5, values kept away from the clamp points.
  MatrixD c = a;
  for (int i = 0; i < c.size(); ++i) {
    if (std::abs(std::abs(c.data()[i]) - 0.5) < 0.02) c.data()[i] *= 1.1;
  }
  expect_gradients_match([](Tape<double>&, const Vars& v) { return clamp(v[0], -0.5, 0.5); }, {c});
  expect_gradients_match([](Tape<double>&, const Vars& v) { return huber(v[0], 0.5); }, {c});
  // relu passes nothing for negative inputs.
  Tape<double> t;
  V x = t.variable(a);
  t.backward(sum(relu(x)));
  const MatrixD g = t.grad(x);
  for (int i = 0; i < a.size(); ++i) EXPECT_EQ(g.data()[i], a.data()[i] > 0 ? 1.0 : 0.0);
}

TEST(Tape, MinimumMaximumGradients) {
  Rng rng(5);
  const MatrixD a = random_matrix(rng, 4, 3);
  MatrixD b = random_matrix(rng, 4, 3);
  for (int i = 0; i < b.size(); ++i) {
    if (std::abs(a.data()[i] - b.data()[i]) < 0.05) b.data()[i] += 0.1;
  }
  expect_gradients_match([](Tape<double>&, const Vars& v) { return minimum(v[0], v[1]); }, {a, b});
  expect_gradients_match([](Tape<double>&, const Vars& v) { return maximum(v[0], v[1]); }, {a, b});
  const MatrixD row = random_matrix(rng, 1, 3, 2.0, 3.0);
  expect_gradients_match([](Tape<double>&, const Vars& v) { return minimum(v[0], v[1]); },
                         {a, row});
}

TEST(Tape, ReductionGradients) {
  Rng rng(6);
  const MatrixD a = random_matrix(rng, 5, 4);
  expect_gradients_match([](Tape<double>&, const Vars& v) { return sum(v[0]); }, {a});
  expect_gradients_match([](Tape<double>&, const Vars& v) { return mean(v[0]); }, {a});
  expect_gradients_match([](Tape<double>&, const Vars& v) { return row_sum(v[0]); }, {a});
  expect_gradients_match([](Tape<double>&, const Vars& v) { return row_max(v[0]); }, {a});
  expect_gradients_match([](Tape<double>&, const Vars& v) { return log_softmax(v[0] * 3.0); }, {a});
}

TEST(Tape, LogSoftmaxIsStableAndNormalized) {
  Tape<double> t(false);
  MatrixD big(2, 3);
  big << 1000, 1001, 1002, -1000, 0, 1000;
  const MatrixD y = log_softmax(t.constant(big)).value();
  for (int r = 0; r < 2; ++r) {
    EXPECT_TRUE(y.row(r).allFinite());
    EXPECT_NEAR(y.row(r).array().exp().sum(), 1.0, 1e-12);
  }
}

TEST(Tape, IndexingGradients) {
  Rng rng(7);
  const MatrixD a = random_matrix(rng, 4, 5), b = random_matrix(rng, 4, 2);
  const std::vector<int> idx = {0, 4, 2, 2};
  expect_gradients_match([&](Tape<double>&, const Vars& v) { return gather(v[0], idx); }, {a});
  expect_gradients_match([](Tape<double>&, const Vars& v) { return concat_cols(v[0], v[1]); },
                         {a, b});
  expect_gradients_match([](Tape<double>&, const Vars& v) { return slice_cols(v[0], 1, 3); }, {a});
  expect_gradients_match([](Tape<double>&, const Vars& v) { return slice_rows(v[0], 1, 2); }, {a});
  const MatrixD c = random_matrix(rng, 3, 5);
  expect_gradients_match(
      [](Tape<double>&, const Vars& v) { return concat_rows<double>({v[0], v[1], v[0]}); }, {a, c});
  Tape<double> t(false);
  const MatrixD g = gather(t.constant(a), idx).value();
  for (int i = 0; i < 4; ++i) EXPECT_EQ(g(i, 0), a(i, idx[i]));
  const MatrixD stacked = concat_rows<double>({t.constant(a), t.constant(c)}).value();
  EXPECT_EQ(stacked.rows(), 7);
  EXPECT_EQ(stacked.row(5), c.row(1));
  EXPECT_EQ(slice_rows(t.constant(a), 2, 2).value().row(0), a.row(2));
  EXPECT_THROW(slice_rows(t.constant(a), 3, 2), std::invalid_argument);
  EXPECT_THROW(concat_rows<double>({t.constant(a), t.constant(b)}), std::invalid_argument);
  EXPECT_THROW(gather(t.constant(a), {0, 1}), std::invalid_argument);
  EXPECT_THROW(gather(t.constant(a), {0, 1, 2, 5}), std::invalid_argument);
}

TEST(Tape, StopGradientBlocksTheGradient) {
  Tape<double> t;
  V x = t.variable(MatrixD::Constant(2, 2, 3.0));
  t.backward(sum(x * stop_gradient(x)));
  EXPECT_TRUE(t.grad(x).isApproxToConstant(3.0));
}

// Direct loops over the definition, to check conv2d's forward values.
MatrixD naive_conv(const MatrixD& x, const MatrixD& w, const MatrixD& b, const Conv2dShape& s) {
  MatrixD out(x.rows(), s.out_size());
  const int oh = s.out_height(), ow = s.out_width(), k = s.kernel_height;
  for (int n = 0; n < x.rows(); ++n)
    for (int o = 0; o < s.out_channels; ++o)
      for (int y = 0; y < oh; ++y)
        for (int xx = 0; xx < ow; ++xx) {
          double acc = b(0, o);
          for (int c = 0; c < s.in_channels; ++c)
            for (int i = 0; i < k; ++i)
              for (int j = 0; j < k; ++j) {
                const int iy = y * s.stride - s.padding + i, ix = xx * s.stride - s.padding + j;
                if (iy < 0 || iy >= s.in_height || ix < 0 || ix >= s.in_width) continue;
                acc += w(o, (c * k + i) * k + j) * x(n, (c * s.in_height + iy) * s.in_width + ix);
              }
          out(n, (o * oh + y) * ow + xx) = acc;
        }
  return out;
}

// Two input channels, three 3x3 filters: the conv tests' layer.
Conv2dShape conv_shape(int height, int width, int stride, int padding) {
  Conv2dShape s;
  s.in_channels = 2;
  s.in_height = height;
  s.in_width = width;
  s.out_channels = 3;
  s.kernel_height = s.kernel_width = 3;
  s.stride = stride;
  s.padding = padding;
  return s;
}

TEST(Tape, Conv2dValuesAndGradients) {
  Rng rng(8);
  for (auto [stride, padding] : std::vector<std::pair<int, int>>{{1, 1}, {2, 0}, {2, 1}}) {
    const Conv2dShape s = conv_shape(5, 4, stride, padding);
    const MatrixD x = random_matrix(rng, 2, s.in_size()), w = random_matrix(rng, 3, s.patch_size()),
                  b = random_matrix(rng, 1, 3);
    Tape<double> t(false);
    const MatrixD y = conv2d(t.constant(x), t.constant(w), t.constant(b), s).value();
    EXPECT_LT((y - naive_conv(x, w, b, s)).cwiseAbs().maxCoeff(), 1e-12);
    expect_gradients_match(
        [s](Tape<double>&, const Vars& v) { return conv2d(v[0], v[1], v[2], s); }, {x, w, b});
    // The input's gradient alone (constant weights: the attacks' passes) is the same.
    Tape<double> all, input_only;
    V xa = all.variable(x), wa = all.variable(w), ba = all.variable(b);
    all.backward(sum(square(conv2d(xa, wa, ba, s))));
    V xi = input_only.variable(x);
    input_only.backward(sum(square(conv2d(xi, input_only.constant(w), input_only.constant(b), s))));
    EXPECT_LT((all.grad(xa) - input_only.grad(xi)).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(Tape, ErrorsOnBadShapes) {
  Tape<double> t;
  V a = t.variable(MatrixD::Zero(3, 2)), b = t.variable(MatrixD::Zero(2, 3));
  EXPECT_THROW(a + b, std::invalid_argument);
  EXPECT_THROW(matmul(a, a), std::invalid_argument);
  EXPECT_THROW(t.backward(a), std::invalid_argument);  // not 1x1
  Tape<double> other;
  V c = other.variable(MatrixD::Zero(3, 2));
  EXPECT_THROW(a + c, std::invalid_argument);
}

TEST(Tape, NonRecordingTapeKeepsNoGradients) {
  Tape<float> t(false);
  Var<float> x = t.variable(Matrix::Ones(2, 2));
  Var<float> y = sum(tanh(x));
  EXPECT_FALSE(t.requires_grad(y));
  EXPECT_THROW(t.backward(y), std::logic_error);
}

TEST(Tape, ParameterGradientsAccumulateIntoTheCallersBuffer) {
  std::vector<double> w = {1, 2, 3, 4, 5, 6}, gw(6, 10.0);
  Tape<double> t;
  V p = t.parameter(w.data(), 2, 3, gw.data());
  t.backward(sum(p * p));
  for (int i = 0; i < 6; ++i) EXPECT_DOUBLE_EQ(gw[i], 10.0 + 2 * w[i]);  // added, not assigned
}

TEST(Tape, SharedSubexpressionsSumTheirGradients) {
  Tape<double> t;
  V x = t.variable(MatrixD::Constant(1, 1, 2.0));
  V y = x * x;  // used twice below
  t.backward(y * y + y);
  // d/dx (x^4 + x^2) = 4x^3 + 2x = 36
  EXPECT_DOUBLE_EQ(t.grad(x)(0, 0), 36.0);
}

}  // namespace
}  // namespace sa_rl::nn

namespace sa_rl::nn {
namespace {

TEST(Tape, ShapeOpsGradients) {
  Rng rng(9);
  const MatrixD a = test::random_matrix(rng, 3, 4);
  using Vs = std::vector<Var<double>>;
  test::expect_gradients_match([](Tape<double>&, const Vs& v) { return reshape(v[0], 6, 2); }, {a});
  test::expect_gradients_match([](Tape<double>&, const Vs& v) { return repeat_rows(v[0], 3); },
                               {a});
  test::expect_gradients_match([](Tape<double>&, const Vs& v) { return tile_rows(v[0], 2); }, {a});
  test::expect_gradients_match([](Tape<double>&, const Vs& v) { return repeat_cols(v[0], 2); },
                               {a});
  MatrixD mask = MatrixD::Zero(3, 4);
  mask(0, 1) = mask(2, 3) = mask(1, 0) = 1;
  const MatrixD b = test::random_matrix(rng, 3, 4);
  test::expect_gradients_match([&](Tape<double>&, const Vs& v) { return select(mask, v[0], v[1]); },
                               {a, b});
  Tape<double> t(false);
  const MatrixD r = repeat_rows(t.constant(a), 2).value();
  EXPECT_EQ(MatrixD(r.row(3)), MatrixD(a.row(1)));
  const MatrixD tl = tile_rows(t.constant(a), 2).value();
  EXPECT_EQ(MatrixD(tl.row(4)), MatrixD(a.row(1)));
  const MatrixD rc = repeat_cols(t.constant(a), 2).value();
  EXPECT_EQ(rc(1, 5), a(1, 2));
  EXPECT_EQ(select(mask, t.constant(a), t.constant(b)).value()(0, 1), a(0, 1));
  EXPECT_EQ(select(mask, t.constant(a), t.constant(b)).value()(0, 0), b(0, 0));
}

TEST(Tape, Conv2dMatrixIsTheSameLinearMap) {
  Rng rng(10);
  const Conv2dShape s = conv_shape(5, 6, 2, 1);
  const MatrixD x = test::random_matrix(rng, 4, s.in_size()),
                w = test::random_matrix(rng, 3, s.patch_size()), b = MatrixD::Zero(1, 3);
  Tape<double> t(false);
  const MatrixD conv = conv2d(t.constant(x), t.constant(w), t.constant(b), s).value();
  const MatrixD dense = x * conv2d_matrix(t.constant(w), s).value().transpose();
  EXPECT_LT((conv - dense).cwiseAbs().maxCoeff(), 1e-12);
  test::expect_gradients_match(
      [s](Tape<double>&, const std::vector<Var<double>>& v) { return conv2d_matrix(v[0], s); },
      {w});
}

TEST(Tape, Conv2dTransposeIsTheDenseProductWithoutTheMatrix) {
  Rng rng(11);
  for (auto [stride, padding] : std::vector<std::pair<int, int>>{{1, 0}, {2, 1}, {1, 1}}) {
    const Conv2dShape s = conv_shape(5, 6, stride, padding);
    const MatrixD a = test::random_matrix(rng, 4, s.out_size()),
                  w = test::random_matrix(rng, 3, s.patch_size());
    Tape<double> t(false);
    const MatrixD direct = conv2d_transpose(t.constant(a), t.constant(w), s).value();
    const MatrixD dense = a * conv2d_matrix(t.constant(w), s).value();
    ASSERT_EQ(direct.rows(), 4);
    ASSERT_EQ(direct.cols(), s.in_size());
    EXPECT_LT((direct - dense).cwiseAbs().maxCoeff(), 1e-12);
    test::expect_gradients_match(
        [s](Tape<double>&, const std::vector<Var<double>>& v) {
          return conv2d_transpose(v[0], v[1], s);
        },
        {a, w});
  }
  Tape<double> t(false);
  const Conv2dShape s = conv_shape(4, 4, 1, 0);  // out_size 12, patch 18
  EXPECT_THROW(
      conv2d_transpose(t.constant(MatrixD::Zero(1, 5)), t.constant(MatrixD::Zero(3, 18)), s),
      std::invalid_argument);
}

}  // namespace
}  // namespace sa_rl::nn

namespace sa_rl::nn {
namespace {

TEST(Tape, ValueReferencesSurviveLaterOperations) {
  Tape<double> t;
  Var<double> x = t.variable(MatrixD::Constant(3, 2, 1.5));
  const MatrixD& v = x.value();
  for (int i = 0; i < 5000; ++i) t.constant(MatrixD::Zero(2, 2));
  EXPECT_EQ(v.rows(), 3);
  EXPECT_TRUE(v.isApproxToConstant(1.5));
}

}  // namespace
}  // namespace sa_rl::nn
