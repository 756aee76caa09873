// import_atla_model.py on models in the ATLA reference's torch.save layout, written without torch
// by test/tools/write_reference_model.py with the outputs PyTorch's conventions give: the
// imported checkpoint, read as the evaluator reads it, must act as the reference's network
// does (the LSTM's two biases summed, the gate order, the ZFilter's statistics, a transposed
// weight's strides), and bad files are refused naming what is wrong.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "sa_rl/algorithms/checkpoint.h"
#include "sa_rl/common/atomic_file.h"
#include "tool_runner.h"

namespace sa_rl {
namespace {

const std::string kScripts = std::string(SA_RL_SOURCE_DIR) + "/scripts/";
const std::string kWriter =
    "/usr/bin/python3 " + std::string(SA_RL_SOURCE_DIR) + "/test/tools/write_reference_model.py";

test::ToolResult import_model(const std::string& args) {
  return test::run_tool("/usr/bin/python3 " + kScripts + "import_atla_model.py", args);
}

// Writes the reference-layout model of `kind` into dir, imports it into dir/checkpoint.
nlohmann::json write_and_import(const test::ScratchDir& dir, const std::string& kind,
                                const std::string& algorithm, const std::string& format = "zip") {
  const test::ToolResult w = test::run_tool(
      kWriter, "--kind " + kind + " --format " + format + " --out " + dir.file(""));
  EXPECT_EQ(w.exit_code, 0) << w.out;
  const test::ToolResult r = import_model(dir.file("model.model") + " --out " +
                                          dir.file("checkpoint") + " --env Hopper-v3 --algorithm " +
                                          algorithm);
  EXPECT_EQ(r.exit_code, 0) << r.out;
  return nlohmann::json::parse(read_file(dir.file("expected.json")));
}

void expect_rows_near(const Matrix& got, const std::vector<float>& want, const std::string& what) {
  ASSERT_EQ(got.rows(), 1);
  ASSERT_EQ(got.cols(), static_cast<Eigen::Index>(want.size())) << what;
  for (size_t j = 0; j < want.size(); ++j) EXPECT_NEAR(got(0, j), want[j], 2e-5) << what << " [" << j << "]";
}

Matrix row(const std::vector<float>& x) {
  Matrix m(1, static_cast<Eigen::Index>(x.size()));
  for (size_t j = 0; j < x.size(); ++j) m(0, j) = x[j];
  return m;
}

TEST(ImportAtlaModel, AnLstmPolicyActsAsTheReferencesNetworkStepByStep) {
  const test::ScratchDir dir("import_atla_lstm");
  const nlohmann::json expected = write_and_import(dir, "lstm", "atla_sa_ppo_lstm_sgld");
  const algorithms::Checkpoint c = algorithms::read_checkpoint(dir.file("checkpoint"));
  EXPECT_EQ(c.policy.kind, algorithms::PolicyKind::kRecurrentGaussian);
  EXPECT_EQ(c.policy.algorithm, "atla_sa_ppo_lstm_sgld");
  EXPECT_EQ(c.env, "Hopper-v3");
  EXPECT_EQ(c.state["imported_from"]["file"], "model.model");
  ASSERT_TRUE(c.policy.policy.recurrent.has_value());
  ASSERT_TRUE(c.policy.recurrent_value.has_value());
  ASSERT_TRUE(c.policy.policy.observation_filter.has_value());
  EXPECT_EQ(c.policy.policy.log_std, expected["log_std"].get<std::vector<float>>());
  const nn::RecurrentNetwork& mean = *c.policy.policy.recurrent;
  const nn::RecurrentNetwork& value = *c.policy.recurrent_value;
  nn::LstmState<float> mean_state = nn::LstmState<float>::zeros(1, mean.hidden_size());
  nn::LstmState<float> value_state = nn::LstmState<float>::zeros(1, value.hidden_size());
  const auto observations = expected["observations"].get<std::vector<std::vector<float>>>();
  for (size_t t = 0; t < observations.size(); ++t) {
    const Matrix x = c.policy.policy.observation_filter->normalize(row(observations[t]));
    expect_rows_near(mean.predict_step(x, mean_state),
                     expected["policy"][t].get<std::vector<float>>(), "mean at step " + std::to_string(t));
    expect_rows_near(value.predict_step(x, value_state),
                     expected["value"][t].get<std::vector<float>>(), "value at step " + std::to_string(t));
  }
}

// The MLP in the legacy format (torch.save before PyTorch 1.6, as most released files are).
TEST(ImportAtlaModel, AnMlpPolicyInTheLegacyFormatActsAsTheReferencesNetwork) {
  const test::ScratchDir dir("import_atla_mlp");
  const nlohmann::json expected = write_and_import(dir, "mlp", "sa_ppo_convex", "legacy");
  const algorithms::Checkpoint c = algorithms::read_checkpoint(dir.file("checkpoint"));
  EXPECT_EQ(c.policy.kind, algorithms::PolicyKind::kGaussian);
  ASSERT_FALSE(c.policy.policy.recurrent.has_value());
  ASSERT_TRUE(c.policy.value.has_value());
  const auto observations = expected["observations"].get<std::vector<std::vector<float>>>();
  for (size_t t = 0; t < observations.size(); ++t) {
    const Matrix x = c.policy.policy.observation_filter->normalize(row(observations[t]));
    expect_rows_near(c.policy.policy.network.predict(x),
                     expected["policy"][t].get<std::vector<float>>(), "mean " + std::to_string(t));
    expect_rows_near(c.policy.value->predict(x), expected["value"][t].get<std::vector<float>>(),
                     "value " + std::to_string(t));
  }
}

TEST(ImportAtlaModel, FilesThatAreNotSuchModelsAreRefusedNamingWhatIsWrong) {
  const test::ScratchDir dir("import_atla_bad");
  std::filesystem::create_directories(dir.path());
  write_file_atomically(dir.file("text.model"), "not a zip archive\n");
  test::ToolResult r = import_model(dir.file("text.model") + " --out " + dir.file("out") +
                                    " --env Hopper-v3 --algorithm ppo");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("not a torch.save file"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "out"));
  // A zip archive of another pickle: its keys are named.
  ASSERT_EQ(test::run_tool("/usr/bin/python3 -c",
                           "\"import pickle, zipfile; z = zipfile.ZipFile('" + dir.file("other.model") +
                               "', 'w'); z.writestr('archive/data.pkl', pickle.dumps({'net': 1}, 2))\"")
                .exit_code,
            0);
  r = import_model(dir.file("other.model") + " --out " + dir.file("out") +
                   " --env Hopper-v3 --algorithm ppo");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("no 'policy_model' state dict (keys: net)"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "out"));
}

}  // namespace
}  // namespace sa_rl
