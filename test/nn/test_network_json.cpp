#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>

#include "input_error.h"
#include "sa_rl/common/error.h"
#include "sa_rl/nn/network_json.h"

namespace sa_rl::nn {
namespace {

using nlohmann::json;

NetworkFile policy_file() {
  Rng rng(1);
  NetworkFile f;
  f.network = Network::mlp(11, {64, 64}, 3, Activation::kTanh, Activation::kIdentity);
  f.network.initialize_orthogonal(rng, std::sqrt(2.0), 0.01);
  f.log_std = {-0.5f, -0.25f, 0.125f};
  ObservationFilter filter(11, 10.0);
  Matrix obs(20, 11);
  for (int i = 0; i < obs.size(); ++i) obs.data()[i] = static_cast<float>(rng.normal() * 3.1);
  filter.apply(obs);
  filter.set_frozen(true);
  f.observation_filter = filter;
  return f;
}

void expect_same(const NetworkFile& a, const NetworkFile& b) {
  EXPECT_EQ(a.network.parameters(), b.network.parameters());  // bitwise
  EXPECT_TRUE(a.network.layout() == b.network.layout());
  ASSERT_EQ(a.network.layers().size(), b.network.layers().size());
  for (size_t i = 0; i < a.network.layers().size(); ++i) {
    EXPECT_EQ(a.network.layers()[i].activation, b.network.layers()[i].activation);
    EXPECT_EQ(a.network.layers()[i].type, b.network.layers()[i].type);
  }
  EXPECT_EQ(a.log_std, b.log_std);
  ASSERT_EQ(a.observation_filter.has_value(), b.observation_filter.has_value());
  if (a.observation_filter) {
    EXPECT_EQ(a.observation_filter->stats().count(), b.observation_filter->stats().count());
    EXPECT_EQ(a.observation_filter->stats().mean(), b.observation_filter->stats().mean());
    EXPECT_EQ(a.observation_filter->stats().m2(), b.observation_filter->stats().m2());
    EXPECT_EQ(a.observation_filter->frozen(), b.observation_filter->frozen());
    EXPECT_EQ(a.observation_filter->clip(), b.observation_filter->clip());
  }
}

TEST(NetworkJson, RoundTripIsExact) {
  const NetworkFile f = policy_file();
  const NetworkFile back = network_from_json(json::parse(network_to_json(f).dump()));
  expect_same(f, back);
  const Matrix x = Matrix::Random(5, 11);
  EXPECT_EQ(f.network.predict(x), back.network.predict(x));
}

TEST(NetworkJson, ConvNetRoundTrip) {
  Rng rng(2);
  NetworkFile f;
  f.network = Network(4, 10, 10);
  f.network.conv2d(16, 3, 1, 0, Activation::kRelu)
      .flatten()
      .dense(128, Activation::kRelu)
      .dense(6, Activation::kIdentity);
  f.network.initialize_uniform(rng);
  const json j = network_to_json(f);
  EXPECT_EQ(j["input"]["channels"], 4);
  EXPECT_EQ(j["layers"][0]["weight"]["shape"], json({16, 4, 3, 3}));
  expect_same(f, network_from_json(json::parse(j.dump())));
}

TEST(NetworkJson, FileRoundTripIsAtomic) {
  const std::string dir =
      std::filesystem::temp_directory_path() / ("sa_rl_json_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/net.json";
  const NetworkFile f = policy_file();
  save_network_file(path, f);
  expect_same(f, load_network_file(path));
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 1);  // no temporary left behind
  std::filesystem::remove_all(dir);
}

TEST(NetworkJson, AcceptsAFilterGivenAsStd) {
  json j = network_to_json(policy_file());
  j["observation_filter"].erase("m2");
  const NetworkFile back = network_from_json(j);
  const NetworkFile orig = policy_file();
  for (int i = 0; i < 11; ++i) {
    EXPECT_NEAR(back.observation_filter->stats().std(i), orig.observation_filter->stats().std(i),
                1e-9);
  }
}

std::string error_of(const json& j) {
  return test::input_error_of([&] { network_from_json(j); });
}

TEST(NetworkJson, ErrorsNameTheKey) {
  const json good = network_to_json(policy_file());
  json j = good;
  j.erase("layers");
  EXPECT_EQ(error_of(j), "layers: missing key");
  j = good;
  j["layers"][1]["weight"]["data"].erase(0);
  EXPECT_EQ(error_of(j), "layers[1].weight.data: expected 4096 numbers, got 4095");
  j = good;
  j["layers"][2]["activation"] = "sigmoid";
  EXPECT_NE(
      error_of(j).find(
          "layers[2].activation: unknown activation 'sigmoid' (expected identity, tanh or relu)"),
      std::string::npos);
  j = good;
  j["layers"][0]["weight"]["shape"] = {11, 64};
  EXPECT_EQ(error_of(j), "layers[0].weight.shape: expected [64, 11]");
  j = good;
  j["layers"][1]["in"] = 32;
  EXPECT_EQ(error_of(j), "layers[1].in: expected 64 (the previous layer's output)");
  j = good;
  j["format"] = "torch";
  EXPECT_EQ(error_of(j), "format: expected \"sa_rl.network\"");
  j = good;
  j["layers"][0]["bias"][3] = "x";
  EXPECT_EQ(error_of(j), "layers[0].bias[3]: expected a number");
  j = good;
  j["layers"][0]["type"] = "lstm";
  EXPECT_NE(error_of(j).find("unknown layer type 'lstm'"), std::string::npos);
  j = good;
  j["observation_filter"]["mean"].erase(0);
  EXPECT_EQ(error_of(j), "observation_filter.mean: expected 11 numbers, got 10");
}

TEST(NetworkJson, LoadErrorsNameTheFile) {
  const std::string path = std::filesystem::temp_directory_path() / "sa_rl_bad.json";
  FILE* f = std::fopen(path.c_str(), "w");
  std::fputs("{not json", f);
  std::fclose(f);
  try {
    load_network_file(path);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path + ": not valid JSON", 0), 0u);
  }
  std::remove(path.c_str());
  EXPECT_THROW(load_network_file("/nonexistent/net.json"), InputError);
}

}  // namespace
}  // namespace sa_rl::nn
