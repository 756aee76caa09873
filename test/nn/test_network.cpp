#include <gtest/gtest.h>

#include <string>

#include "gradcheck.h"
#include "sa_rl/nn/network.h"

namespace sa_rl::nn {
namespace {

using test::expect_gradients_match;
using test::random_matrix;

// Gradient of sum(R * net(x)) with respect to the parameters, by central differences.
void expect_parameter_gradients_match(const BasicNetwork<double>& net, const MatrixD& x) {
  Rng rng(17);
  const MatrixD weights = random_matrix(rng, x.rows(), net.output_size());
  test::expect_parameter_gradients_match(
      net, [&](const BasicNetwork<double>& n, std::vector<double>* grad) {
        Tape<double> tape(grad != nullptr);
        Var<double> l = sum(n.forward(tape, tape.constant(x), grad) * tape.constant(weights));
        if (grad != nullptr) tape.backward(l);
        return l.value()(0, 0);
      });
}

TEST(Network, LayoutIsContiguousAndNamed) {
  const Network net = Network::mlp(11, {64, 64}, 3, Activation::kTanh, Activation::kIdentity);
  const ParameterLayout& l = net.layout();
  ASSERT_EQ(l.tensors.size(), 6u);
  EXPECT_EQ(l.tensors[0].name, "layers.0.weight");
  EXPECT_EQ(l.tensors[0].shape, (std::vector<int>{64, 11}));
  EXPECT_EQ(l.tensors[5].name, "layers.2.bias");
  size_t offset = 0;
  for (const ParameterTensor& t : l.tensors) {
    EXPECT_EQ(t.offset, offset);
    offset += t.size;
  }
  EXPECT_EQ(l.total, offset);
  EXPECT_EQ(l.total, size_t(11 * 64 + 64 + 64 * 64 + 64 + 64 * 3 + 3));
  EXPECT_EQ(net.parameters().size(), l.total);
  EXPECT_EQ(net.output_size(), 3);
}

TEST(Network, ForwardMatchesTheFormula) {
  Rng rng(1);
  BasicNetwork<double> net =
      BasicNetwork<double>::mlp(3, {4}, 2, Activation::kTanh, Activation::kIdentity);
  net.initialize_uniform(rng);
  const MatrixD x = random_matrix(rng, 5, 3);
  const auto& p = net.parameters();
  const Eigen::Map<const MatrixD> w1(p.data(), 4, 3), b1(p.data() + 12, 1, 4),
      w2(p.data() + 16, 2, 4), b2(p.data() + 24, 1, 2);
  const MatrixD h = ((x * w1.transpose()).rowwise() + b1.row(0)).array().tanh();
  const MatrixD expected = (h * w2.transpose()).rowwise() + b2.row(0);
  EXPECT_LT((net.predict(x) - expected).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Network, MlpGradientsForEveryActivation) {
  for (Activation act : {Activation::kTanh, Activation::kRelu, Activation::kIdentity}) {
    Rng rng(2);
    BasicNetwork<double> net = BasicNetwork<double>::mlp(4, {6, 5}, 3, act, Activation::kTanh);
    net.initialize_uniform(rng);
    const MatrixD x = random_matrix(rng, 7, 4);
    expect_parameter_gradients_match(net, x);
    expect_gradients_match(
        [&](Tape<double>& t, const std::vector<Var<double>>& v) { return net.forward(t, v[0]); },
        {x});
  }
}

TEST(Network, ConvNetGradients) {
  Rng rng(3);
  BasicNetwork<double> net(2, 6, 6);
  net.conv2d(3, 3, 1, 1, Activation::kRelu)
      .conv2d(4, 3, 2, 0, Activation::kTanh)
      .flatten()
      .dense(5, Activation::kIdentity);
  net.initialize_uniform(rng);
  EXPECT_EQ(net.layers()[1].conv.out_height(), 2);
  const MatrixD x = random_matrix(rng, 3, 72);
  expect_parameter_gradients_match(net, x);
  expect_gradients_match(
      [&](Tape<double>& t, const std::vector<Var<double>>& v) { return net.forward(t, v[0]); },
      {x});
}

TEST(Network, FloatGradientsAgreeWithDouble) {
  Rng rng(4);
  Network net = Network::mlp(11, {64, 64}, 3, Activation::kTanh, Activation::kIdentity);
  net.initialize_orthogonal(rng, std::sqrt(2.0), 0.01);
  const BasicNetwork<double> net_d = net.cast<double>();
  const MatrixD x = random_matrix(rng, 32, 11);
  std::vector<float> gf(net.layout().total, 0.0f);
  std::vector<double> gd(net.layout().total, 0.0);
  Tape<float> tf;
  tf.backward(sum(square(net.forward(tf, tf.constant(x.cast<float>()), &gf))));
  Tape<double> td;
  td.backward(sum(square(net_d.forward(td, td.constant(x), &gd))));
  for (size_t i = 0; i < gf.size(); ++i)
    ASSERT_NEAR(gf[i], gd[i], 1e-4 * std::max(1.0, std::abs(gd[i])));
}

TEST(Network, OrthogonalInitialization) {
  Rng rng(5);
  Network net = Network::mlp(11, {64}, 3, Activation::kTanh, Activation::kIdentity);
  net.initialize_orthogonal(rng, 2.0, 0.5);
  const auto& t = net.layout().tensors;
  const Eigen::Map<const Matrix> w0(net.parameters().data() + t[0].offset, 64, 11);
  // 64 x 11: orthonormal columns scaled by the gain.
  EXPECT_LT((w0.transpose() * w0 - 4.0f * Matrix::Identity(11, 11)).cwiseAbs().maxCoeff(), 1e-4);
  const Eigen::Map<const Matrix> w1(net.parameters().data() + t[2].offset, 3, 64);
  EXPECT_LT((w1 * w1.transpose() - 0.25f * Matrix::Identity(3, 3)).cwiseAbs().maxCoeff(), 1e-5);
  for (size_t i = 0; i < t[1].size; ++i) EXPECT_EQ(net.parameters()[t[1].offset + i], 0.0f);
}

TEST(Network, SameSeedGivesBitIdenticalResults) {
  auto run = [](uint64_t seed) {
    Rng rng(seed);
    Network net = Network::mlp(11, {64, 64}, 3, Activation::kTanh, Activation::kIdentity);
    net.initialize_orthogonal(rng, 1.0, 0.01);
    Matrix x(8, 11);
    for (int i = 0; i < x.size(); ++i) x.data()[i] = static_cast<float>(rng.normal());
    std::vector<float> g(net.layout().total, 0.0f);
    Tape<float> t;
    t.backward(sum(net.forward(t, t.constant(x), &g)));
    return std::make_pair(net.parameters(), g);
  };
  EXPECT_EQ(run(7), run(7));
  EXPECT_NE(run(7).first, run(8).first);
}

TEST(Network, RejectsBadShapes) {
  Network net(4);
  net.dense(3, Activation::kRelu);
  Tape<float> t;
  EXPECT_THROW(net.forward(t, t.constant(Matrix::Zero(2, 5))), std::invalid_argument);
  EXPECT_THROW(Network(4).conv2d(2, 3, 1, 0, Activation::kRelu), std::invalid_argument);
  EXPECT_THROW(Network(1, 4, 4).dense(3, Activation::kRelu),
               std::invalid_argument);  // flatten first
  EXPECT_THROW(Network(1, 2, 2).conv2d(2, 3, 1, 0, Activation::kRelu), std::invalid_argument);
  EXPECT_THROW(net.set_parameters(std::vector<float>(3)), std::invalid_argument);
}

// The tape-free pass against the network on a tape, at x with output gradient g: equal values and
// input gradients, bit for bit (the same products in the same order), twice (the second pass
// reuses the first one's buffers).
void expect_input_gradient_equals_the_tape(const Network& net, const Matrix& x, const Matrix& g,
                                           const std::string& what) {
  Tape<float> t;
  Var<float> xv = t.variable(x);
  Var<float> y = net.forward(t, xv);
  t.backward(sum(y * t.constant(g)));
  EXPECT_GT(t.grad(xv).cwiseAbs().maxCoeff(), 0.0f) << what;
  InputGradient<float> pass(net);
  for (int repeat = 0; repeat < 2; ++repeat) {
    EXPECT_TRUE(pass.forward(x) == y.value()) << what;
    EXPECT_TRUE(pass.backward(g) == t.grad(xv)) << what;
  }
  EXPECT_TRUE(net.predict(x) == y.value()) << what << ": predict() is the same pass";
}

Matrix random_floats(Rng& rng, Eigen::Index rows, Eigen::Index cols, bool uniform) {
  Matrix m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i)
    m.data()[i] = static_cast<float>(uniform ? rng.uniform() : rng.normal());
  return m;
}

TEST(InputGradient, EqualsTheTapeExactly) {
  Rng rng(31);
  for (Activation act : {Activation::kTanh, Activation::kRelu}) {
    for (Activation out : {Activation::kIdentity, Activation::kTanh}) {
      Network net = Network::mlp(11, {64, 64}, 3, act, out);
      net.initialize_uniform(rng);
      const Matrix x = random_floats(rng, 64, 11, false), g = random_floats(rng, 64, 3, false);
      expect_input_gradient_equals_the_tape(net, x, g, to_string(act) + " " + to_string(out));
    }
  }
  // Without layers (or with flatten alone) the network is the identity, as on the tape.
  Network flat(2, 1, 2);
  flat.flatten();
  for (const Network& identity : {Network(4), flat}) {
    const Matrix x = random_floats(rng, 3, 4, false), g = random_floats(rng, 3, 4, false);
    InputGradient<float> pass(identity);
    EXPECT_TRUE(pass.forward(x) == x);
    EXPECT_TRUE(pass.backward(g) == g);
    EXPECT_TRUE(identity.predict(x) == x);
    EXPECT_THROW(pass.forward(random_floats(rng, 3, 5, false)), std::invalid_argument);
  }
}

// Conv layers too (SA-DQN's PGD and the pgd attack): strided and padded, two conv layers (the
// second one's input gradient goes through the first), a dense head.
TEST(InputGradient, EqualsTheTapeExactlyThroughConvLayers) {
  Rng rng(32);
  for (const auto& [stride, padding] :
       {std::make_pair(1, 0), std::make_pair(1, 1), std::make_pair(2, 1)}) {
    Network net(3, 7, 6);
    net.conv2d(5, 3, stride, padding, Activation::kRelu)
        .conv2d(4, 2, 1, 0, Activation::kTanh)
        .flatten()
        .dense(16, Activation::kRelu)
        .dense(3, Activation::kIdentity);
    net.initialize_uniform(rng);
    const Matrix x = random_floats(rng, 9, net.input_size(), true);
    const Matrix g = random_floats(rng, 9, 3, false);
    expect_input_gradient_equals_the_tape(
        net, x, g, "stride " + std::to_string(stride) + ", padding " + std::to_string(padding));
    InputGradient<float> pass(net);
    EXPECT_THROW(pass.forward(Matrix::Zero(2, net.input_size() + 1)), std::invalid_argument);
  }
}

}  // namespace
}  // namespace sa_rl::nn
