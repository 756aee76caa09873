#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "gradcheck.h"
#include "sa_rl/bounds/bounds.h"
#include "sa_rl/common/error.h"
#include "sa_rl/nn/network_json.h"
#include "sa_rl/nn/optimizer.h"
#include "tool_runner.h"

namespace sa_rl::bounds {
namespace {

using nn::Activation;
using nn::BasicNetwork;
using nn::LayerType;
using nn::MatrixD;
using nn::Tape;
using test::random_matrix;
using NetD = BasicNetwork<double>;

NetD random_mlp(Rng& rng, int in, std::vector<int> hidden, int out, Activation act,
                Activation out_act = Activation::kIdentity, double scale = 1.5) {
  NetD net = NetD::mlp(in, hidden, out, act, out_act);
  net.initialize_uniform(rng);
  for (double& p : net.parameters()) p *= scale;  // larger weights: more unstable neurons
  return net;
}

NetD random_convnet(Rng& rng) {
  NetD net(2, 5, 5);
  net.conv2d(3, 3, 1, 1, Activation::kRelu)
      .conv2d(2, 3, 2, 0, Activation::kTanh)
      .flatten()
      .dense(3, Activation::kIdentity);
  net.initialize_uniform(rng);
  return net;
}

struct Case {
  const char* name;
  Method method;
  double beta;  // < 0: plain compute_bounds
};
const Case kCases[] = {{"ibp", Method::kIbp, -1},
                       {"crown-ibp", Method::kCrownIbp, -1},
                       {"crown", Method::kCrown, -1},
                       {"alpha-crown", Method::kAlphaCrown, -1},
                       {"mixed crown", Method::kCrown, 0.4},
                       {"mixed crown-ibp", Method::kCrownIbp, 0.7}};

std::pair<MatrixD, MatrixD> bounds_of(const NetD& net, const InputBox<double>& box, const Case& c,
                                      const Specification<double>* spec = nullptr) {
  Tape<double> tape(false);
  const OutputBounds<double> b = c.beta < 0 ? compute_bounds(tape, net, box, c.method, spec)
                                            : mixed_bounds(tape, net, box, c.beta, c.method, spec);
  return {b.lower.value(), b.upper.value()};
}

MatrixD apply_spec(const MatrixD& y, const Specification<double>* spec) {
  if (spec == nullptr) return y;
  const int k = spec->rows_per_sample;
  MatrixD out(y.rows(), k);
  for (int i = 0; i < y.rows(); ++i) {
    for (int r = 0; r < k; ++r) {
      const int row = spec->per_sample ? i * k + r : r;
      out(i, r) = spec->matrix.row(row).dot(y.row(i));
    }
  }
  return out;
}

// Points of the box where the network is pushed hardest: random points, corners, and projected
// gradient ascent/descent on every bounded quantity.
std::vector<MatrixD> probe_points(const NetD& net, const InputBox<double>& box, Rng& rng,
                                  const Specification<double>* spec) {
  std::vector<MatrixD> points;
  const MatrixD width = box.upper - box.lower;
  for (int s = 0; s < 60; ++s) {
    MatrixD x = box.lower;
    for (int i = 0; i < x.size(); ++i) {
      const double u = s < 20 ? (rng.uniform() < 0.5 ? 0.0 : 1.0) : rng.uniform();
      x.data()[i] += u * width.data()[i];
    }
    points.push_back(x);
  }
  const int k = static_cast<int>(apply_spec(net.predict(box.lower), spec).cols());
  for (int out = 0; out < k; ++out) {
    for (double sign : {1.0, -1.0}) {
      MatrixD x = (box.lower + box.upper) * 0.5;
      for (int step = 0; step < 30; ++step) {
        Tape<double> t;
        Var<double> xv = t.variable(x);
        Var<double> y = net.forward(t, xv);
        if (spec != nullptr) {
          MatrixD pick = MatrixD::Zero(x.rows(), net.output_size());
          for (int i = 0; i < x.rows(); ++i) {
            pick.row(i) = spec->matrix.row(spec->per_sample ? i * k + out : out);
          }
          t.backward(sum(y * t.constant(pick)) * sign);
        } else {
          t.backward(sum(slice_cols(y, out, 1)) * sign);
        }
        x += (width * 0.1).cwiseProduct(t.grad(xv).array().sign().matrix());
        x = x.cwiseMax(box.lower).cwiseMin(box.upper);
      }
      points.push_back(x);
    }
  }
  return points;
}

void expect_sound(const NetD& net, const InputBox<double>& box, Rng& rng,
                  const Specification<double>* spec = nullptr) {
  const std::vector<MatrixD> points = probe_points(net, box, rng, spec);
  for (const Case& c : kCases) {
    SCOPED_TRACE(c.name);
    const auto [lb, ub] = bounds_of(net, box, c, spec);
    for (const MatrixD& x : points) {
      const MatrixD y = apply_spec(net.predict(x), spec);
      ASSERT_TRUE((y.array() >= lb.array() - 1e-9).all()) << "below the lower bound";
      ASSERT_TRUE((y.array() <= ub.array() + 1e-9).all()) << "above the upper bound";
    }
  }
}

TEST(Bounds, SoundOnRandomNetworks) {
  Rng rng(1);
  for (Activation act : {Activation::kTanh, Activation::kRelu}) {
    for (double radius : {0.05, 0.3, 1.0}) {
      const NetD net = random_mlp(rng, 5, {8, 7}, 3, act);
      const InputBox<double> box = linf_box<double>(random_matrix(rng, 6, 5), radius);
      expect_sound(net, box, rng);
    }
  }
  // Mixed activations, a tanh output (DDPG's actor) and a conv net.
  const NetD mixed = [&] {
    NetD n(4);
    n.dense(6, Activation::kTanh)
        .dense(6, Activation::kRelu)
        .dense(5, Activation::kIdentity)
        .dense(2, Activation::kTanh);
    n.initialize_uniform(rng);
    return n;
  }();
  expect_sound(mixed, linf_box<double>(random_matrix(rng, 5, 4), 0.4), rng);
  expect_sound(random_convnet(rng), linf_box<double>(random_matrix(rng, 3, 50), 0.2), rng);
}

// DDPG's actor: bounds of the pre-tanh output, tanh applied to both ends. Sound on sampled
// points (box corners and the search's worst points included), never looser than relaxing the
// tanh (beta = 0), and for beta = 1 exactly IBP's.
TEST(Bounds, MonotoneHeadBoundsAreSoundAndTighter) {
  Rng rng(21);
  for (Activation hidden : {Activation::kRelu, Activation::kTanh}) {
    NetD net = random_mlp(rng, 5, {12, 9}, 3, hidden);
    NetD head(5);
    head.dense(12, hidden).dense(9, hidden).dense(3, Activation::kTanh);
    head.set_parameters(net.parameters());
    for (double radius : {0.05, 0.4}) {
      const InputBox<double> box = linf_box<double>(random_matrix(rng, 6, 5), radius);
      const std::vector<MatrixD> points = probe_points(head, box, rng, nullptr);
      for (double beta : {0.0, 0.5, 1.0}) {
        for (Method inner : {Method::kCrownIbp, Method::kCrown}) {
          Tape<double> t(false);
          const OutputBounds<double> b = monotone_head_bounds(t, head, box, beta, inner);
          for (const MatrixD& x : points) {
            const MatrixD y = head.predict(x);
            ASSERT_TRUE((y.array() >= b.lower.value().array() - 1e-9).all()) << beta;
            ASSERT_TRUE((y.array() <= b.upper.value().array() + 1e-9).all()) << beta;
          }
          if (beta == 0.0) {
            const OutputBounds<double> relaxed = compute_bounds(t, head, box, inner);
            EXPECT_TRUE((b.upper.value().array() <= relaxed.upper.value().array() + 1e-9).all());
            EXPECT_TRUE((b.lower.value().array() >= relaxed.lower.value().array() - 1e-9).all());
          }
          if (beta == 1.0) {
            const OutputBounds<double> ibp = compute_bounds(t, head, box, Method::kIbp);
            EXPECT_LT((b.upper.value() - ibp.upper.value()).cwiseAbs().maxCoeff(), 1e-12);
          }
        }
      }
    }
  }
}

TEST(Bounds, SoundWithSpecifications) {
  Rng rng(2);
  const NetD net = random_mlp(rng, 4, {10}, 4, Activation::kRelu);
  const MatrixD x = random_matrix(rng, 5, 4);
  const InputBox<double> box = linf_box<double>(x, 0.2);
  const Specification<double> shared = Specification<double>::shared(random_matrix(rng, 3, 4));
  expect_sound(net, box, rng, &shared);
  MatrixD per_sample = random_matrix(rng, 5 * 2, 4);
  const Specification<double> rows = Specification<double>::per_sample_rows(per_sample, 2);
  expect_sound(net, box, rng, &rows);
}

TEST(Bounds, SoundOnATrainedNetwork) {
  Rng rng(3);
  nn::Network net = nn::Network::mlp(6, {16, 16}, 2, Activation::kTanh, Activation::kIdentity);
  net.initialize_orthogonal(rng, std::sqrt(2.0), 1.0);
  nn::Adam adam(net.layout().total, nn::AdamOptions{1e-2f});
  const nn::Matrix x = random_matrix(rng, 256, 6).cast<float>();
  nn::Matrix y(256, 2);
  y.col(0) = (3 * x.col(0)).array().sin();
  y.col(1) = x.col(1).cwiseProduct(x.col(2)) * 4;
  double first = 0, last = 0;
  for (int step = 0; step < 400; ++step) {
    std::vector<float> g(net.layout().total, 0.0f);
    nn::Tape<float> t;
    Var<float> loss = mean(square(net.forward(t, t.constant(x), &g) - t.constant(y)));
    t.backward(loss);
    (step == 0 ? first : last) = loss.value()(0, 0);
    adam.step(net.parameters(), g);
  }
  ASSERT_LT(last, 0.5 * first);  // it did learn something
  const NetD trained = net.cast<double>();
  expect_sound(trained, linf_box<double>(random_matrix(rng, 8, 6), 0.1), rng);
}

TEST(Bounds, ZeroRadiusGivesTheValue) {
  Rng rng(4);
  for (Activation act : {Activation::kTanh, Activation::kRelu}) {
    const NetD net = random_mlp(rng, 5, {8, 8}, 3, act, Activation::kTanh);
    const MatrixD x = random_matrix(rng, 7, 5);
    const MatrixD y = net.predict(x);
    for (const Case& c : kCases) {
      const auto [lb, ub] = bounds_of(net, linf_box<double>(x, 0.0), c);
      EXPECT_LT((lb - y).cwiseAbs().maxCoeff(), 1e-9) << c.name;
      EXPECT_LT((ub - y).cwiseAbs().maxCoeff(), 1e-9) << c.name;
    }
  }
}

TEST(Bounds, LinearNetworksAreBoundedExactly) {
  Rng rng(5);
  const NetD net = random_mlp(rng, 4, {6, 5}, 3, Activation::kIdentity);
  const MatrixD x = random_matrix(rng, 4, 4);
  const InputBox<double> box = linf_box<double>(x, 0.3);
  // The composed affine map W x + b; its exact range over the box is W c + b +- |W| r.
  MatrixD w = MatrixD::Identity(4, 4), b = MatrixD::Zero(1, 4);
  for (size_t t = 0; t < net.layout().tensors.size(); t += 2) {
    const auto& wt = net.layout().tensors[t];
    const auto& bt = net.layout().tensors[t + 1];
    const Eigen::Map<const MatrixD> wl(net.parameters().data() + wt.offset, wt.shape[0],
                                       wt.shape[1]);
    const Eigen::Map<const MatrixD> bl(net.parameters().data() + bt.offset, 1, bt.shape[0]);
    b = b * wl.transpose() + bl;
    w = wl * w;
  }
  const MatrixD c = (x * w.transpose()).rowwise() + b.row(0);
  const MatrixD r = MatrixD::Constant(4, 4, 0.3) * w.cwiseAbs().transpose();
  for (Method m : {Method::kCrown, Method::kCrownIbp}) {
    const auto [lb, ub] = bounds_of(net, box, {"", m, -1});
    EXPECT_LT((lb - (c - r)).cwiseAbs().maxCoeff(), 1e-12) << to_string(m);
    EXPECT_LT((ub - (c + r)).cwiseAbs().maxCoeff(), 1e-12) << to_string(m);
  }
  // IBP is exact for one affine layer, looser through several.
  const auto [ilb, iub] = bounds_of(net, box, {"", Method::kIbp, -1});
  EXPECT_GT((iub - ilb).sum(), (2 * r).sum() + 1e-6);
  const NetD one = random_mlp(rng, 4, {}, 3, Activation::kIdentity);
  MatrixD direct_lb, direct_ub;
  {
    const auto& wt = one.layout().tensors[0];
    const Eigen::Map<const MatrixD> wl(one.parameters().data() + wt.offset, 3, 4);
    const Eigen::Map<const MatrixD> bl(one.parameters().data() + wt.size, 1, 3);
    const MatrixD cc = (x * wl.transpose()).rowwise() + bl.row(0);
    const MatrixD rr = MatrixD::Constant(4, 4, 0.3) * wl.cwiseAbs().transpose();
    direct_lb = cc - rr;
    direct_ub = cc + rr;
  }
  const auto [olb, oub] = bounds_of(one, box, {"", Method::kIbp, -1});
  EXPECT_LT((olb - direct_lb).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((oub - direct_ub).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Bounds, CrownIsTighterThanIbpOnAverage) {
  Rng rng(6);
  for (Activation act : {Activation::kTanh, Activation::kRelu}) {
    for (int trial = 0; trial < 4; ++trial) {
      const NetD net = random_mlp(rng, 6, {16, 16}, 3, act);
      const InputBox<double> box = linf_box<double>(random_matrix(rng, 16, 6), 0.1);
      const auto [il, iu] = bounds_of(net, box, {"", Method::kIbp, -1});
      const auto [cl, cu] = bounds_of(net, box, {"", Method::kCrown, -1});
      EXPECT_LE((cu - cl).mean(), (iu - il).mean()) << "trial " << trial;
    }
  }
}

// d/dparams of a weighted sum of both bounds, against central differences.
void expect_bound_gradients(const NetD& net, const InputBox<double>& box, const Case& c) {
  if (c.method == Method::kAlphaCrown) return;  // no parameter gradients (BadInput)
  SCOPED_TRACE(c.name);
  Rng rng(7);
  const MatrixD wl = random_matrix(rng, box.lower.rows(), net.output_size());
  const MatrixD wu = random_matrix(rng, box.lower.rows(), net.output_size());
  test::expect_parameter_gradients_match(
      net,
      [&](const NetD& n, std::vector<double>* grad) {
        Tape<double> t(grad != nullptr);
        const OutputBounds<double> b =
            c.beta < 0 ? compute_bounds(t, n, box, c.method, nullptr, grad)
                       : mixed_bounds(t, n, box, c.beta, c.method, nullptr, grad);
        Var<double> l = sum(b.lower * t.constant(wl)) + sum(b.upper * t.constant(wu));
        if (grad != nullptr) t.backward(l);
        return l.value()(0, 0);
      },
      1e-5);
}

TEST(Bounds, GradientsWithRespectToParameters) {
  Rng rng(8);
  // Radius 0 makes every tanh interval narrow (tangent lines), 0.3 mixes convex, concave and
  // crossing pieces, 2 makes most of them cross zero.
  for (Activation act : {Activation::kTanh, Activation::kRelu}) {
    const NetD net = random_mlp(rng, 3, {5, 4}, 2, act, Activation::kIdentity, 1.0);
    const MatrixD x = random_matrix(rng, 4, 3);
    for (double radius : {0.0, 0.3, 2.0}) {
      SCOPED_TRACE("radius " + std::to_string(radius));
      const InputBox<double> box = linf_box<double>(x, radius);
      for (const Case& c : kCases) expect_bound_gradients(net, box, c);
    }
  }
  const NetD conv = random_convnet(rng);
  const InputBox<double> box = linf_box<double>(random_matrix(rng, 2, 50), 0.1);
  for (const Case& c : kCases) expect_bound_gradients(conv, box, c);
}

// Conv layers are bounded by convolutions (IBP) and transposed convolutions (backward passes),
// not through their dense matrices: the bounds must be those of the dense-equivalent network.
TEST(Bounds, ConvLayersBoundLikeTheirDenseEquivalent) {
  Rng rng(12);
  const NetD conv = random_convnet(rng);
  NetD dense(conv.input_size());
  std::vector<double> params;
  Tape<double> t(false);
  size_t tensor = 0;
  for (const nn::LayerSpec& layer : conv.layers()) {
    if (layer.type == LayerType::kFlatten) continue;
    const nn::ParameterTensor& wt = conv.layout().tensors[tensor];
    const nn::ParameterTensor& bt = conv.layout().tensors[tensor + 1];
    tensor += 2;
    const MatrixD w = Eigen::Map<const MatrixD>(conv.parameters().data() + wt.offset, wt.shape[0],
                                                static_cast<Eigen::Index>(wt.size) / wt.shape[0]);
    const MatrixD b = Eigen::Map<const MatrixD>(conv.parameters().data() + bt.offset, 1, bt.size);
    MatrixD dw = w, db = b;
    if (layer.type == LayerType::kConv2d) {
      dw = nn::conv2d_matrix(t.constant(w), layer.conv).value();
      db = nn::repeat_cols(t.constant(b), layer.conv.out_height() * layer.conv.out_width()).value();
    }
    dense.dense(static_cast<int>(dw.rows()), layer.activation);
    params.insert(params.end(), dw.data(), dw.data() + dw.size());
    params.insert(params.end(), db.data(), db.data() + db.size());
  }
  dense.set_parameters(params);
  const InputBox<double> box = linf_box<double>(random_matrix(rng, 4, 50), 0.15);
  MatrixD rows = MatrixD::Zero(8, 3);  // per-sample margins Q_0 - Q_1 and Q_2 - Q_1
  for (int i = 0; i < 4; ++i) {
    rows(2 * i, 0) = rows(2 * i + 1, 2) = 1;
    rows(2 * i, 1) = rows(2 * i + 1, 1) = -1;
  }
  const auto spec = Specification<double>::per_sample_rows(rows, 2);
  for (const Case& c : kCases) {
    for (const Specification<double>* sp :
         {static_cast<const Specification<double>*>(nullptr), &spec}) {
      SCOPED_TRACE(std::string(c.name) + (sp ? " with a specification" : ""));
      const auto [lc, uc] = bounds_of(conv, box, c, sp);
      const auto [ld, ud] = bounds_of(dense, box, c, sp);
      EXPECT_LT((lc - ld).cwiseAbs().maxCoeff(), 1e-9);
      EXPECT_LT((uc - ud).cwiseAbs().maxCoeff(), 1e-9);
    }
  }
}

TEST(Bounds, FloatAgreesWithDouble) {
  Rng rng(9);
  const NetD net = random_mlp(rng, 11, {64, 64}, 3, Activation::kTanh);
  const MatrixD x = random_matrix(rng, 16, 11);
  const nn::Network netf = net.cast<float>();
  for (const Case& c : kCases) {
    const auto [lb, ub] = bounds_of(net, linf_box<double>(x, 0.075), c);
    Tape<float> t(false);
    const OutputBounds<float> f =
        compute_bounds(t, netf, linf_box<float>(x.cast<float>(), 0.075f), c.method);
    if (c.beta >= 0 || c.method == Method::kAlphaCrown) continue;  // optimized: paths differ
    EXPECT_LT((f.lower.value().cast<double>() - lb).cwiseAbs().maxCoeff(), 1e-4) << c.name;
    EXPECT_LT((f.upper.value().cast<double>() - ub).cwiseAbs().maxCoeff(), 1e-4) << c.name;
  }
}

TEST(TanhRelaxation, SoundOnEveryKindOfInterval) {
  Rng rng(11);
  int crossing = 0;
  for (double scale : {1e-7, 0.01, 0.3, 2.0, 8.0, 60.0, 700.0}) {
    for (int trial = 0; trial < 400; ++trial) {
      double l = scale * (2 * rng.uniform() - 1), u = scale * (2 * rng.uniform() - 1);
      if (l > u) std::swap(l, u);
      if (l < 0 && u > 0) ++crossing;
      const LinearRelaxation r = tanh_relaxation(l, u);
      for (int k = 0; k <= 200; ++k) {
        const double x = l + (u - l) * k / 200.0, y = std::tanh(x);
        ASSERT_LE(r.lower_slope * x + r.lower_bias, y + 1e-12)
            << "[" << l << ", " << u << "] at " << x;
        ASSERT_GE(r.upper_slope * x + r.upper_bias, y - 1e-12)
            << "[" << l << ", " << u << "] at " << x;
      }
    }
  }
  EXPECT_GT(crossing, 1000);
}

TEST(TanhRelaxation, CrossingZeroTakesTheSecantOrTheTangentThroughTheFarEnd) {
  // [-0.5, 3]: the secant starts under the curve at -0.5 (lower line) but ends above the
  // curve's slope at 3, so the upper line is the tangent that passes (just) over (-0.5, tanh).
  const double l = -0.5, u = 3;
  const LinearRelaxation r = tanh_relaxation(l, u);
  const double secant = (std::tanh(u) - std::tanh(l)) / (u - l);
  EXPECT_NEAR(r.lower_slope, secant, 1e-12);
  EXPECT_NEAR(r.lower_slope * l + r.lower_bias, std::tanh(l), 1e-12);
  const double over = r.upper_slope * l + r.upper_bias - std::tanh(l);
  EXPECT_GE(over, 0);
  EXPECT_LT(over, 0.01 * r.upper_slope + 1e-9);  // the table's step, moved along the tangent
  EXPECT_GT(r.upper_slope, 1 - std::tanh(u) * std::tanh(u));  // a tangent left of u
  // The mirror interval mirrors the lines (tanh is odd).
  const LinearRelaxation m = tanh_relaxation(-u, -l);
  EXPECT_NEAR(m.upper_slope, r.lower_slope, 1e-12);
  EXPECT_NEAR(m.upper_bias, -r.lower_bias, 1e-12);
  EXPECT_NEAR(m.lower_slope, r.upper_slope, 1e-12);
  EXPECT_NEAR(m.lower_bias, -r.upper_bias, 1e-12);
  // One-sided pieces: secant and tangent at the midpoint.
  const LinearRelaxation concave = tanh_relaxation(0.5, 2.5);
  EXPECT_NEAR(concave.upper_slope, 1 - std::pow(std::tanh(1.5), 2), 1e-12);
  EXPECT_NEAR(concave.lower_slope, (std::tanh(2.5) - std::tanh(0.5)) / 2, 1e-12);
  EXPECT_THROW(tanh_relaxation(1, 0), std::invalid_argument);
}

// auto_LiRPA's IBP, CROWN-IBP and CROWN bounds on an 11-64-64-3 tanh network (a peer's fixture):
// ours are the verifier's, in double and in float.
TEST(Bounds, EqualAutoLirpaOnATanhNetwork) {
  std::ifstream in(test::fixture("auto_lirpa_tanh_bounds.json"));
  ASSERT_TRUE(in) << "missing fixture";
  const nlohmann::json fixture = nlohmann::json::parse(in);
  const nn::Network netf = nn::network_from_json(fixture.at("network")).network;
  const NetD net = netf.cast<double>();
  const auto& states = fixture.at("states");
  MatrixD x(states.size(), net.input_size());
  for (int i = 0; i < x.rows(); ++i)
    for (int j = 0; j < x.cols(); ++j) x(i, j) = states[i][j].get<double>();
  auto matrix = [&](const nlohmann::json& rows) {
    MatrixD m(rows.size(), rows[0].size());
    for (int i = 0; i < m.rows(); ++i)
      for (int j = 0; j < m.cols(); ++j) m(i, j) = rows[i][j].get<double>();
    return m;
  };
  auto expect_equal = [](const MatrixD& ours, const MatrixD& theirs, const std::string& what) {
    ASSERT_EQ(ours.rows(), theirs.rows());
    for (int i = 0; i < ours.size(); ++i) {
      const double t = theirs.data()[i];
      ASSERT_NEAR(ours.data()[i], t, 1e-4 * std::max(1.0, std::abs(t))) << what << " entry " << i;
    }
  };
  const std::pair<const char*, Method> methods[] = {
      {"IBP", Method::kIbp}, {"CROWN-IBP", Method::kCrownIbp}, {"CROWN", Method::kCrown}};
  const auto& eps = fixture.at("eps");
  for (size_t e = 0; e < eps.size(); ++e) {
    const double radius = eps[e].get<double>();
    for (const auto& [name, method] : methods) {
      const std::string what = std::string(name) + " eps " + std::to_string(radius);
      const MatrixD lower = matrix(fixture.at("bounds").at(name).at("lower")[e]);
      const MatrixD upper = matrix(fixture.at("bounds").at(name).at("upper")[e]);
      Tape<double> t(false);
      const OutputBounds<double> d = compute_bounds(t, net, linf_box<double>(x, radius), method);
      expect_equal(d.lower.value(), lower, what + " lower (double)");
      expect_equal(d.upper.value(), upper, what + " upper (double)");
      Tape<float> tf(false);
      const OutputBounds<float> f = compute_bounds(
          tf, netf, linf_box<float>(x.cast<float>(), static_cast<float>(radius)), method);
      expect_equal(f.lower.value().cast<double>(), lower, what + " lower (float)");
      expect_equal(f.upper.value().cast<double>(), upper, what + " upper (float)");
    }
  }
}

// alpha-CROWN starts from CROWN's lines and keeps the best bound: never looser, per entry, and
// tighter on average on networks with unstable neurons (tanh and ReLU), with specifications
// too; more iterations never loosen it; zero iterations is CROWN.
TEST(AlphaCrown, NeverLooserThanCrownAndTighterOnAverage) {
  Rng rng(12);
  struct Net {
    NetD net;
    double radius;
  };
  std::vector<Net> nets;
  for (Activation act : {Activation::kTanh, Activation::kRelu})
    nets.push_back({random_mlp(rng, 6, {16, 16}, 3, act), 0.2});
  std::ifstream in(test::fixture("auto_lirpa_tanh_bounds.json"));
  nets.push_back(
      {nn::network_from_json(nlohmann::json::parse(in).at("network")).network.cast<double>(), 0.3});
  const Specification<double> spec =
      Specification<double>::shared((MatrixD(2, 3) << 1, -1, 0, 0, 1, -1).finished());
  for (const Net& n : nets) {
    const InputBox<double> box =
        linf_box<double>(random_matrix(rng, 8, n.net.input_size()), n.radius);
    for (const Specification<double>* s :
         {static_cast<const Specification<double>*>(nullptr), &spec}) {
      Tape<double> t(false);
      const auto crown = compute_bounds(t, n.net, box, Method::kCrown, s);
      AlphaCrownOptions none, few, more;
      none.iterations = 0;
      few.iterations = 5;
      more.iterations = 30;
      const auto zero = compute_bounds(t, n.net, box, Method::kAlphaCrown, s, nullptr, none);
      const auto a5 = compute_bounds(t, n.net, box, Method::kAlphaCrown, s, nullptr, few);
      const auto a30 = compute_bounds(t, n.net, box, Method::kAlphaCrown, s, nullptr, more);
      EXPECT_EQ(zero.lower.value(), crown.lower.value());
      EXPECT_EQ(zero.upper.value(), crown.upper.value());
      EXPECT_TRUE((a5.lower.value().array() >= crown.lower.value().array()).all());
      EXPECT_TRUE((a5.upper.value().array() <= crown.upper.value().array()).all());
      EXPECT_TRUE((a30.lower.value().array() >= a5.lower.value().array()).all());
      EXPECT_TRUE((a30.upper.value().array() <= a5.upper.value().array()).all());
      const double crown_width = (crown.upper.value() - crown.lower.value()).mean();
      const double alpha_width = (a30.upper.value() - a30.lower.value()).mean();
      EXPECT_LT(alpha_width, 0.995 * crown_width) << "no tightening";
    }
  }
}

TEST(AlphaCrown, MonotoneHeadBoundsAreSoundAndTighter) {
  Rng rng(13);
  const NetD net = random_mlp(rng, 5, {12, 12}, 2, Activation::kRelu, Activation::kTanh);
  const InputBox<double> box = linf_box<double>(random_matrix(rng, 6, 5), 0.3);
  Tape<double> t(false);
  const auto crown = monotone_head_bounds(t, net, box, 0.0, Method::kCrown);
  const auto alpha = monotone_head_bounds(t, net, box, 0.0, Method::kAlphaCrown);
  EXPECT_TRUE((alpha.lower.value().array() >= crown.lower.value().array()).all());
  EXPECT_TRUE((alpha.upper.value().array() <= crown.upper.value().array()).all());
  const std::vector<MatrixD> points = probe_points(net, box, rng, nullptr);
  for (const MatrixD& x : points) {
    const MatrixD y = net.predict(x);
    ASSERT_TRUE((y.array() >= alpha.lower.value().array() - 1e-9).all());
    ASSERT_TRUE((y.array() <= alpha.upper.value().array() + 1e-9).all());
  }
  EXPECT_THROW(monotone_head_bounds(t, net, box, 0.5, Method::kAlphaCrown), std::invalid_argument);
}

TEST(Bounds, InputBoxes) {
  MatrixD x(2, 3);
  x << 0.0, 1.0, 9.95, -9.99, 0.5, 0.0;
  const InputBox<double> b = linf_box<double>(x, {0.1, 0.2, 0.3}, std::make_pair(-10.0, 10.0));
  EXPECT_DOUBLE_EQ(b.lower(0, 1), 0.8);
  EXPECT_DOUBLE_EQ(b.upper(0, 2), 10.0);  // clipped
  EXPECT_DOUBLE_EQ(b.lower(1, 0), -10.0);
  EXPECT_THROW(linf_box<double>(x, {0.1, 0.2}), std::invalid_argument);
  EXPECT_THROW(linf_box<double>(x, -0.1), std::invalid_argument);
}

TEST(Bounds, BadInput) {
  Rng rng(10);
  const NetD net = random_mlp(rng, 3, {4}, 2, Activation::kRelu);
  Tape<double> t(false);
  EXPECT_THROW(
      compute_bounds(t, net, linf_box<double>(random_matrix(rng, 2, 4), 0.1), Method::kCrown),
      std::invalid_argument);
  InputBox<double> inverted = linf_box<double>(random_matrix(rng, 2, 3), 0.1);
  std::swap(inverted.lower, inverted.upper);
  EXPECT_THROW(compute_bounds(t, net, inverted, Method::kIbp), std::invalid_argument);
  const Specification<double> wrong = Specification<double>::shared(MatrixD::Ones(2, 3));
  EXPECT_THROW(compute_bounds(t, net, linf_box<double>(random_matrix(rng, 2, 3), 0.1),
                              Method::kCrown, &wrong),
               std::invalid_argument);
  try {
    method_from_string("beta-crown");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              "unknown bound method 'beta-crown' (expected ibp, crown-ibp, crown or alpha-crown)");
  }
  EXPECT_EQ(method_from_string("alpha-crown"), Method::kAlphaCrown);
  std::vector<double> grad(net.layout().total, 0.0);
  Tape<double> recording;
  EXPECT_THROW(compute_bounds(recording, net, linf_box<double>(random_matrix(rng, 2, 3), 0.1),
                              Method::kAlphaCrown, nullptr, &grad),
               std::invalid_argument);
  AlphaCrownOptions negative;
  negative.iterations = -1;
  EXPECT_THROW(compute_bounds(t, net, linf_box<double>(random_matrix(rng, 2, 3), 0.1),
                              Method::kAlphaCrown, nullptr, nullptr, negative),
               std::invalid_argument);
}

}  // namespace
}  // namespace sa_rl::bounds
