// The recurrent network (nn/recurrent_network.h): a step is embedding, LSTM step, output; the
// gradients of a loss over a sequence with respect to every parameter of the three parts against
// central differences; the tape-free step equal to the tape's; the reference's initialization;
// the JSON format and its refusals.

#include <gtest/gtest.h>

#include <cmath>

#include "gradcheck.h"
#include "input_error.h"
#include "sa_rl/common/error.h"
#include "sa_rl/nn/network_json.h"
#include "sa_rl/nn/recurrent_network.h"

namespace sa_rl::nn {
namespace {

using test::random_matrix;
using NetD = BasicRecurrentNetwork<double>;

TEST(RecurrentNetwork, AStepIsEmbeddingLstmAndOutput) {
  Rng rng(1);
  NetD net(3, 5, 4, 2);
  net.initialize_reference(rng, 0.5, 1.0);
  const MatrixD x = random_matrix(rng, 2, 3);
  LstmState<double> s{random_matrix(rng, 2, 4), random_matrix(rng, 2, 4)};
  LstmState<double> by_parts = s;
  const MatrixD y = net.predict_step(x, s);
  const MatrixD h = net.lstm().predict_step(net.embedding().predict(x), by_parts);
  EXPECT_LE((y - net.output().predict(h)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LE((s.c - by_parts.c).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(y.cols(), 2);
  EXPECT_EQ(net.parameter_count(), net.embedding().layout().total + net.lstm().layout().total +
                                       net.output().layout().total);
}

// The reference's initialization: orthogonal embedding rows scaled by its gain (0.01), the
// output's by 1, zero biases, the LSTM inside +-1/sqrt(hidden).
TEST(RecurrentNetwork, ReferenceInitialization) {
  Rng rng(2);
  RecurrentNetwork net(11, 64, 64, 3);
  net.initialize_reference(rng);
  const auto& e = net.embedding().parameters();
  using RowMajor = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const Eigen::Map<const RowMajor> w(e.data(), 64, 11);  // the weight, shape [64, 11]
  const Matrix gram = w.transpose() * w;
  // 64 x 11 with orthonormal columns times 0.01: W^T W = 1e-4 I.
  EXPECT_LE((gram - Matrix::Identity(11, 11) * 1e-4f).cwiseAbs().maxCoeff(), 1e-8f);
  for (size_t k = 64 * 11; k < e.size(); ++k) EXPECT_EQ(e[k], 0.0f);  // bias
  const float bound = 1.0f / 8.0f;
  float largest = 0;
  for (float p : net.lstm().parameters()) largest = std::max(largest, std::abs(p));
  EXPECT_LE(largest, bound);
  EXPECT_GT(largest, 0.9f * bound);
}

// A loss over every output of a 4-step sequence from a given state, against central
// differences of each parameter of the embedding, the LSTM and the output.
TEST(RecurrentNetwork, ParameterGradientsThroughTime) {
  Rng rng(3);
  NetD net(3, 4, 5, 2);
  net.initialize_reference(rng, 0.7, 1.0);
  std::vector<MatrixD> xs, weights;
  for (int t = 0; t < 4; ++t) {
    xs.push_back(random_matrix(rng, 2, 3));
    weights.push_back(random_matrix(rng, 2, 2));
  }
  const LstmState<double> initial{random_matrix(rng, 2, 5), random_matrix(rng, 2, 5)};
  auto loss = [&](const NetD& n, NetD::Gradients* grads) {
    Tape<double> tape(grads != nullptr);
    LstmVars<double> s{tape.constant(initial.h), tape.constant(initial.c)};
    Var<double> total = tape.constant(MatrixD::Zero(1, 1));
    for (int t = 0; t < 4; ++t)
      total = total + sum(n.step(tape, tape.constant(xs[t]), s, grads) * tape.constant(weights[t]));
    if (grads != nullptr) tape.backward(total);
    return total.value()(0, 0);
  };
  NetD::Gradients analytic = net.zero_gradients();
  loss(net, &analytic);
  const double h = 1e-6;
  const auto check = [&](auto part, const std::vector<double>& grad, const char* name) {
    for (size_t k = 0; k < grad.size(); ++k) {
      NetD up = net, down = net;
      part(up)[k] += h;
      part(down)[k] -= h;
      const double numeric = (loss(up, nullptr) - loss(down, nullptr)) / (2 * h);
      ASSERT_NEAR(grad[k], numeric, 1e-6 * std::max(1.0, std::abs(numeric))) << name << " " << k;
    }
  };
  check([](NetD& n) -> std::vector<double>& { return n.embedding().parameters(); },
        analytic.embedding, "embedding");
  check([](NetD& n) -> std::vector<double>& { return n.lstm().parameters(); }, analytic.lstm,
        "lstm");
  check([](NetD& n) -> std::vector<double>& { return n.output().parameters(); }, analytic.output,
        "output");
}

TEST(RecurrentNetwork, TapeFreeStepEqualsTheTapes) {
  Rng rng(4);
  RecurrentNetwork net(6, 8, 8, 3);
  net.initialize_reference(rng, 1.0, 1.0);
  LstmState<float> free_state = LstmState<float>::zeros(3, 8);
  Tape<float> tape(false);
  LstmVars<float> s{tape.constant(free_state.h), tape.constant(free_state.c)};
  for (int t = 0; t < 5; ++t) {
    const Matrix x = random_matrix(rng, 3, 6).cast<float>();
    const Matrix y = net.predict_step(x, free_state);
    const Var<float> out = net.step(tape, tape.constant(x), s);
    EXPECT_LE((y - out.value()).cwiseAbs().maxCoeff(), 1e-6f) << "step " << t;
  }
  EXPECT_LE((free_state.h - s.h.value()).cwiseAbs().maxCoeff(), 1e-6f);
}

TEST(RecurrentNetwork, JsonRoundTripAndRefusals) {
  Rng rng(5);
  RecurrentNetwork net(4, 6, 5, 2);
  net.initialize_reference(rng, 1.0, 1.0);
  const nlohmann::json j = recurrent_network_to_json(net);
  const RecurrentNetwork back = recurrent_network_from_json(j);
  EXPECT_EQ(back.embedding().parameters(), net.embedding().parameters());
  EXPECT_EQ(back.lstm().parameters(), net.lstm().parameters());
  EXPECT_EQ(back.output().parameters(), net.output().parameters());
  EXPECT_EQ(recurrent_network_from_json(nlohmann::json::parse(j.dump())).output_size(), 2);

  nlohmann::json wrong = j;
  wrong["type"] = "mlp";
  EXPECT_NE(test::input_error_of([&] { recurrent_network_from_json(wrong); })
                .find("\"type\": \"recurrent\""),
            std::string::npos);
  nlohmann::json missing = j;
  missing.erase("lstm");
  EXPECT_NE(test::input_error_of([&] { recurrent_network_from_json(missing); }).find("no \"lstm\""),
            std::string::npos);
  // An LSTM whose input is not the embedding's size.
  nlohmann::json unchained = j;
  Lstm other(7, 5);
  unchained["lstm"] = lstm_to_json(other);
  EXPECT_NE(test::input_error_of([&] { recurrent_network_from_json(unchained); })
                .find("the sizes do not chain"),
            std::string::npos);
  // An embedding with an activation is not the reference's.
  nlohmann::json activated = j;
  activated["embedding"]["layers"][0]["activation"] = "tanh";
  EXPECT_NE(test::input_error_of([&] { recurrent_network_from_json(activated); })
                .find("one dense layer without activation"),
            std::string::npos);
  nlohmann::json bad_output = j;
  bad_output["output"]["layers"][0]["bias"].erase(0);
  EXPECT_NE(test::input_error_of([&] { recurrent_network_from_json(bad_output); })
                .find("recurrent network: output:"),
            std::string::npos);
}

// A recurrent policy's file (docs/formats.md): "recurrent" in place of "input" and "layers",
// the heads sized by it; and the architecture-plus-parameters form messages carry.
TEST(RecurrentNetwork, NetworkFilesAndMessagesCarryIt) {
  Rng rng(6);
  NetworkFile f;
  f.recurrent = RecurrentNetwork(4, 6, 5, 2);
  f.recurrent->initialize_reference(rng, 1.0, 1.0);
  f.log_std = {-0.5f, 0.25f};
  ObservationFilter filter(4, 10.0);
  Matrix obs = Matrix::Random(20, 4);
  filter.apply(obs);
  f.observation_filter = filter;
  const NetworkFile back = parse_network_file(network_to_json(f).dump(), "policy.json");
  ASSERT_TRUE(back.recurrent.has_value());
  EXPECT_EQ(recurrent_parameters(*back.recurrent), recurrent_parameters(*f.recurrent));
  EXPECT_EQ(back.input_size(), 4);
  EXPECT_EQ(back.output_size(), 2);
  EXPECT_EQ(back.log_std, f.log_std);
  ASSERT_TRUE(back.observation_filter.has_value());
  EXPECT_EQ(back.observation_filter->stats().mean(), filter.stats().mean());
  EXPECT_EQ(back.network.layers().size(), 0u);
  // The heads are sized by the recurrent network's input and output.
  nlohmann::json j = network_to_json(f);
  j["eps_scale"] = {1, 1, 1};
  EXPECT_NE(test::input_error_of([&] { network_from_json(j); }).find("eps_scale"),
            std::string::npos);
  j = network_to_json(f);
  j["recurrent"].erase("output");
  EXPECT_NE(test::input_error_of([&] { network_from_json(j); }).find("recurrent"),
            std::string::npos);

  const nlohmann::json arch = recurrent_architecture_to_json(*f.recurrent);
  EXPECT_TRUE(is_recurrent_architecture(arch));
  EXPECT_FALSE(is_recurrent_architecture(architecture_to_json(f.recurrent->embedding())));
  EXPECT_EQ(arch.dump().find("data"), std::string::npos) << "the architecture has no numbers";
  std::vector<float> p = recurrent_parameters(*f.recurrent);
  const RecurrentNetwork again = recurrent_network_from_architecture(arch, p);
  LstmState<float> s1 = LstmState<float>::zeros(3, 5), s2 = s1;
  const Matrix x = Matrix::Random(3, 4);
  EXPECT_EQ(again.predict_step(x, s1), f.recurrent->predict_step(x, s2));
  std::vector<float> short_p(p.begin(), p.end() - 1);
  EXPECT_NE(test::input_error_of([&] { recurrent_network_from_architecture(arch, short_p); })
                .find("parameters:"),
            std::string::npos);
  std::vector<float> long_p = p;
  long_p.push_back(0);
  EXPECT_NE(test::input_error_of([&] { recurrent_network_from_architecture(arch, long_p); })
                .find("the architecture has " + std::to_string(p.size())),
            std::string::npos);
  p[f.recurrent->embedding().parameters().size() + 3] = NAN;  // inside the LSTM's share
  EXPECT_NE(test::input_error_of([&] { recurrent_network_from_architecture(arch, p); })
                .find("non-finite"),
            std::string::npos);
}

}  // namespace
}  // namespace sa_rl::nn
