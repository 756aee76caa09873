// read_checkpoint on the committed pendulum checkpoint and on broken copies of it.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "input_error.h"
#include "sa_rl/algorithms/checkpoint.h"
#include "sa_rl/common/atomic_file.h"
#include "sa_rl/common/error.h"
#include "sa_rl/envs/env.h"
#include "sa_rl/nn/network_json.h"
#include "tool_runner.h"

namespace sa_rl::algorithms {
namespace {

namespace fs = std::filesystem;
using test::fixture;
using test::ScratchDir;

const std::string kCheckpoint = fixture("ppo_pendulum");

// A copy of the fixture with `file` replaced by `text` ("" removes it).
std::string broken_copy(const ScratchDir& scratch, const std::string& file,
                        const std::string& text) {
  fs::create_directories(scratch.path());
  fs::copy(kCheckpoint, scratch.path(),
           fs::copy_options::recursive | fs::copy_options::overwrite_existing);
  if (text.empty())
    fs::remove(scratch.file(file));
  else
    write_file_atomically(scratch.file(file), text);
  return scratch.path().string();
}

std::string error_of(const std::string& dir) {
  return test::input_error_of([&] { read_checkpoint(dir); });
}

TEST(Checkpoint, ReadsTheLearnersFiles) {
  const Checkpoint c = read_checkpoint(kCheckpoint);
  EXPECT_EQ(c.env, "InvertedPendulum-v2");
  EXPECT_EQ(c.policy.algorithm, "ppo");
  EXPECT_EQ(c.policy.version, 100u);
  EXPECT_EQ(c.state["iteration"], 100);
  EXPECT_EQ(c.policy.policy.network.input_size(), 4);
  EXPECT_EQ(c.policy.policy.network.output_size(), 1);
  ASSERT_EQ(c.policy.policy.log_std.size(), 1u);
  ASSERT_TRUE(c.policy.policy.observation_filter.has_value());
  // Readers evaluate the policy: its filter must not move with what it sees.
  EXPECT_TRUE(c.policy.policy.observation_filter->frozen());
  ASSERT_TRUE(c.policy.value.has_value());
  EXPECT_EQ(c.policy.value->input_size(), 4);
}

TEST(Checkpoint, ValueNetworkIsOptional) {
  ScratchDir scratch("checkpoint_no_value");
  const Checkpoint c = read_checkpoint(broken_copy(scratch, "value.json", ""));
  EXPECT_FALSE(c.policy.value.has_value());
  EXPECT_EQ(c.policy.version, 100u);
}

TEST(Checkpoint, BrokenFilesAreNamed) {
  ScratchDir scratch("checkpoint_broken");
  const std::string dir = scratch.path().string();
  struct Case {
    std::string file, text, error;
  };
  const std::vector<Case> cases = {
      {"state.json", "{\"version\": ", "state.json: not valid JSON"},
      {"state.json", "{\"iteration\": 3}", "state.json: expected an unsigned integer 'version'"},
      {"state.json", "{\"version\": -1}", "state.json: expected an unsigned integer 'version'"},
      {"state.json", "[1, 2]", "state.json: expected an unsigned integer 'version'"},
      {"state.json", "{\"version\": 3, \"env\": 7}",
       "state.json: expected 'env' to be a task name"},
      {"state.json", "{\"version\": 3, \"algorithm\": []}",
       "state.json: expected 'algorithm' to be a name"},
      {"state.json", "", "state.json: cannot open file"},
      {"policy.json", "", "policy.json: cannot open file"},
  };
  for (const Case& c : cases) {
    const std::string error = error_of(broken_copy(scratch, c.file, c.text));
    EXPECT_NE(error.find(c.error), std::string::npos) << c.file << " '" << c.text << "': " << error;
    EXPECT_NE(error.find(dir), std::string::npos) << error;
    fs::remove_all(scratch.path());
  }
  EXPECT_NE(error_of(scratch.file("absent")).find("not a directory"), std::string::npos);
}

}  // namespace
}  // namespace sa_rl::algorithms

namespace sa_rl::algorithms {
namespace {

// Every agent shipped under models/agents/ (scripts/ship_agent.py) loads, fits its task, and its
// manifest entry says what its own files say.
TEST(ShippedAgents, EveryOneLoadsFitsItsTaskAndMatchesItsManifest) {
  const fs::path dir = fs::path(SA_RL_SOURCE_DIR) / "models" / "agents";
  const nlohmann::json manifest =
      nlohmann::json::parse(read_file((dir / "manifest.json").string()));
  ASSERT_GE(manifest.size(), 1u);
  for (const auto& [name, entry] : manifest.items()) {
    SCOPED_TRACE(name);
    const Checkpoint c = read_checkpoint((dir / name).string());
    EXPECT_EQ(c.env, entry["env"]);
    EXPECT_EQ(c.policy.algorithm, entry["algorithm"]);
    const auto env = envs::make_env(c.env);
    EXPECT_EQ(c.policy.policy.input_size(), env->observation_size());
    // A Q network has an output per discrete action.
    EXPECT_EQ(c.policy.policy.output_size(),
              is_q_policy(c.policy) ? env->num_actions() : env->action_size());
    // V(s) for PPO agents (recurrent for LSTM ones); DDPG's critic Q(s, a) takes the action too;
    // a DQN agent's policy is its Q network, with no other.
    if (is_q_policy(c.policy)) {
      EXPECT_FALSE(c.policy.value);
    } else if (is_recurrent(c.policy)) {
      ASSERT_TRUE(c.policy.recurrent_value);
      EXPECT_EQ(c.policy.recurrent_value->input_size(), env->observation_size());
    } else {
      ASSERT_TRUE(c.policy.value);
      EXPECT_EQ(c.policy.value->input_size(),
                env->observation_size() + (is_deterministic(c.policy) ? env->action_size() : 0));
    }
    EXPECT_EQ(c.state["iteration"], entry["iteration"]);
    EXPECT_EQ(c.state.value("training_attack", nlohmann::json()), entry["training_attack"]);
    EXPECT_FALSE(entry["command"].get<std::string>().empty());
    EXPECT_NE(entry["command"].get<std::string>().find("seed:=" +
                                                       std::to_string(entry["seed"].get<int>())),
              std::string::npos);
    EXPECT_GT(entry["train_seconds"].get<double>(), 0.0);
    const nlohmann::json sweep =
        nlohmann::json::parse(read_file((dir / name / "sweep.json").string()));
    EXPECT_EQ(sweep["env"], c.env);
    EXPECT_EQ(sweep["policy_version"], c.policy.version);
    for (const auto& [eps, r] : entry["results"].items()) {
      EXPECT_DOUBLE_EQ(r["natural"].get<double>(),
                       sweep["results"][eps]["natural"]["mean"].get<double>());
      EXPECT_EQ(r["best_attack"], sweep["results"][eps]["best_attack"]);
    }
    // An ATLA agent's adversary: a checkpoint of its own, one perturbation entry per state entry
    // (SA-RL's), or one direction entry per action (PA-ATLA's director); of the agent's kind
    // (an LSTM agent's adversary is an LSTM).
    if (entry.contains("atla_adversary")) {
      const Checkpoint a =
          read_checkpoint((dir / name / entry["atla_adversary"].get<std::string>()).string());
      const bool director = a.state["adversary_of"].value("kind", std::string("sa_rl")) == "paad";
      EXPECT_EQ(a.policy.kind, c.policy.kind);
      EXPECT_EQ(a.policy.policy.input_size(), env->observation_size());
      EXPECT_EQ(a.policy.policy.output_size(),
                director ? env->action_size() : env->observation_size());
      EXPECT_TRUE(a.policy.policy.observation_filter.has_value());
      EXPECT_EQ(a.env, c.env);
    }
    // A shipped Robust Sarsa critic (the demo's): Q(s, a) of this task, trained with the settings
    // of the sweep's strongest critic.
    if (entry.contains("rs_critic")) {
      const nn::Network q =
          nn::load_network_file(
              (dir / name / entry["rs_critic"]["file"].get<std::string>()).string())
              .network;
      EXPECT_EQ(q.input_size(), env->observation_size() + env->action_size());
      EXPECT_EQ(q.output_size(), 1);
      const std::string command = entry["rs_critic"]["command"];
      for (const auto& [eps, r] : sweep["results"].items()) {
        std::ostringstream settings;
        settings << "--eps " << r["rs"]["sarsa_eps"].get<double>() << " --lambda "
                 << r["rs"]["lambda"].get<double>();
        EXPECT_NE(command.find(settings.str()), std::string::npos) << command;
      }
    }
  }
}

}  // namespace
}  // namespace sa_rl::algorithms
