// Runs certify_tool as a user would, on networks and states written here.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "sa_rl/bounds/certificates.h"
#include "sa_rl/nn/network_json.h"
#include "tool_runner.h"

namespace sa_rl {
namespace {

using Result = sa_rl::test::ToolResult;

Result run(const std::string& args) { return sa_rl::test::run_tool(TOOL_PATH, args); }

class CertifyToolTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::filesystem::create_directories(dir_);
    Rng rng(1);
    // A Gaussian policy with an observation filter.
    policy_.network =
        nn::Network::mlp(4, {16, 16}, 2, nn::Activation::kTanh, nn::Activation::kIdentity);
    policy_.network.initialize_uniform(rng);
    policy_.log_std = {-0.5f, -0.7f};
    nn::ObservationFilter filter(4, 10.0);
    states_ = nn::Matrix(30, 4);
    for (int i = 0; i < states_.size(); ++i)
      states_.data()[i] = static_cast<float>(2.0 + 3.0 * rng.normal());
    nn::Matrix warm = states_;
    filter.apply(warm);
    filter.set_frozen(true);
    policy_.observation_filter = filter;
    nn::save_network_file(path("policy.json"), policy_);
    nn::NetworkFile q;
    q.network = nn::Network::mlp(4, {16}, 3, nn::Activation::kRelu, nn::Activation::kIdentity);
    q.network.initialize_uniform(rng);
    nn::save_network_file(path("q.json"), q);
    std::ofstream csv(path("states.csv"));
    csv << "# four numbers per state\nx0,x1,x2,x3\n";
    for (int i = 0; i < states_.rows(); ++i) {
      for (int j = 0; j < 4; ++j) csv << (j ? "," : "") << states_(i, j);
      csv << "\n";
    }
  }
  std::string path(const std::string& name) const { return scratch_.file(name); }

  sa_rl::test::ScratchDir scratch_{"certify"};
  const std::filesystem::path& dir_ = scratch_.path();
  nn::NetworkFile policy_;
  nn::Matrix states_;
};

TEST_F(CertifyToolTest, KlCertificateMatchesTheLibrary) {
  const Result r = run("--network " + path("policy.json") + " --states " + path("states.csv") +
                       " --eps 0.1 --method crown --certificate kl --json");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["num_states"], 30);
  EXPECT_TRUE(j["normalized"].get<bool>());
  ASSERT_EQ(j["per_state"].size(), 30u);
  // The same computation by hand: normalize, box of radius eps clipped to +-10, CROWN, KL bound.
  const nn::Matrix z = policy_.observation_filter->normalize(states_);
  nn::Tape<float> t(false);
  const auto b = bounds::compute_bounds(
      t, policy_.network, bounds::linf_box<float>(z, 0.1f, std::make_pair(-10.0f, 10.0f)),
      bounds::Method::kCrown);
  nn::Matrix ls(1, 2);
  ls << -0.5f, -0.7f;
  const nn::Matrix kl =
      bounds::gaussian_kl_upper_bound(b, t.constant(policy_.network.predict(z)), t.constant(ls))
          .value();
  for (int i = 0; i < 30; ++i) {
    EXPECT_NEAR(j["per_state"][i]["kl_upper_bound"].get<double>(), kl(i, 0),
                1e-6 * std::max(1.0f, kl(i, 0)));
  }
  EXPECT_NEAR(j["summary"]["mean"].get<double>(), kl.cast<double>().mean(), 1e-6);
}

TEST_F(CertifyToolTest, TighterMethodsGiveSmallerBounds) {
  auto mean_width = [&](const std::string& m) {
    const Result r = run("--network " + path("policy.json") + " --states " + path("states.csv") +
                         " --eps 0.2 --method " + m + " --json");
    EXPECT_EQ(r.exit_code, 0) << r.out;
    return nlohmann::json::parse(r.out)["summary"]["mean_width"].get<double>();
  };
  EXPECT_LE(mean_width("crown"), mean_width("ibp"));
}

TEST_F(CertifyToolTest, ActionAndDqnCertificates) {
  Result r =
      run("--network " + path("policy.json") + " --states " + path("states.csv") +
          " --eps 0.05 --certificate action --method ibp --json --output " + path("out.json"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  auto j = nlohmann::json::parse(r.out);
  for (const char* k : {"l1", "l2", "linf", "range"}) EXPECT_GE(j["summary"][k].get<double>(), 0.0);
  EXPECT_LE(j["summary"]["linf"].get<double>(), j["summary"]["l1"].get<double>());
  std::ifstream written(path("out.json"));
  EXPECT_EQ(nlohmann::json::parse(written)["summary"], j["summary"]);

  r = run("--network " + path("q.json") + " --states " + path("states.csv") +
          " --eps 0 --certificate dqn --json");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["summary"]["certification_rate"].get<double>(), 1.0);  // eps 0: nothing can change
  EXPECT_FALSE(j["normalized"].get<bool>());
  r = run("--network " + path("q.json") + " --states " + path("states.csv") +
          " --eps 5 --certificate dqn --json");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_LT(nlohmann::json::parse(r.out)["summary"]["certification_rate"].get<double>(), 1.0);
  r = run("--network " + path("q.json") + " --states " + path("states.csv") +
          " --eps 0.01 --certificate dqn");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("action certification rate"), std::string::npos);
}

// alpha-crown's KL certificate is at most crown's, and equals it with 0 iterations.
TEST_F(CertifyToolTest, AlphaCrownTightensTheKlCertificate) {
  const std::string base = "--network " + path("policy.json") + " --states " + path("states.csv") +
                           " --eps 0.3 --certificate kl --json";
  auto mean_of = [](const Result& r) {
    EXPECT_EQ(r.exit_code, 0) << r.out;
    return nlohmann::json::parse(r.out)["summary"]["mean"].get<double>();
  };
  const double crown = mean_of(run(base + " --method crown"));
  const Result alpha = run(base + " --method alpha-crown --alpha-iterations 20");
  EXPECT_EQ(nlohmann::json::parse(alpha.out)["alpha_iterations"], 20);
  EXPECT_LT(mean_of(alpha), crown);
  EXPECT_DOUBLE_EQ(mean_of(run(base + " --method alpha-crown --alpha-iterations 0")), crown);
}

TEST_F(CertifyToolTest, BadInput) {
  const std::string base = "--network " + path("policy.json") + " --states " + path("states.csv");
  Result r = run(base + " --eps 0.1 --method alpha");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(
      r.out.find("unknown bound method 'alpha' (expected ibp, crown-ibp, crown or alpha-crown)"),
      std::string::npos);
  r = run(base + " --eps 0.1 --method alpha-crown --alpha-iterations 2.5");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("--alpha-iterations: expected an integer >= 0"), std::string::npos);
  r = run(base + " --eps -1");
  EXPECT_EQ(r.exit_code, 2);
  r = run(base);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("missing option --eps"), std::string::npos);
  r = run(base + " --eps 0.1 --certificate safety");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("expected bounds, kl, action or dqn"), std::string::npos);
  r = run("--network " + path("q.json") + " --states " + path("states.csv") +
          " --eps 0.1 --certificate kl");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("needs a Gaussian policy"), std::string::npos);
  std::ofstream(path("short.csv")) << "1,2,3,4\n1,2,3\n";
  r = run("--network " + path("policy.json") + " --states " + path("short.csv") + " --eps 0.1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("short.csv: line 2: expected 4 values, got 3"), std::string::npos);
  r = run("--network " + path("missing.json") + " --states " + path("states.csv") + " --eps 0.1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("missing.json: cannot open file"), std::string::npos);
  // A recurrent policy (ppo_lstm): no certificate of its kind is computed, and it says so.
  nn::NetworkFile lstm;
  Rng rng(2);
  lstm.recurrent = nn::RecurrentNetwork(4, 6, 5, 2);
  lstm.recurrent->initialize_reference(rng);
  lstm.log_std = {-0.5f, -0.7f};
  nn::save_network_file(path("lstm.json"), lstm);
  r = run("--network " + path("lstm.json") + " --states " + path("states.csv") +
          " --eps 0.1 --certificate kl");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("lstm.json: a recurrent network: no certificate is computed"),
            std::string::npos)
      << r.out;
}

}  // namespace
}  // namespace sa_rl
