// The trainer interface and the registry: every registered algorithm trained a few fixed-seed
// iterations through its trainer gives the parameters of the same training driven straight
// through its learner (golden_runs.h, the learner node's path before the redesign), bit for bit,
// and the hashes recorded at that commit; a checkpoint saved mid-run and resumed in a new
// trainer continues exactly as the run that never stopped.

#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <set>

#include "golden_actor.h"
#include "input_error.h"
#include "sa_rl/algorithms/checkpoint.h"
#include "sa_rl/algorithms/ppo_trainer.h"
#include "sa_rl/algorithms/recurrent_ppo_trainer.h"
#include "sa_rl/algorithms/trainer.h"
#include "sa_rl/common/atomic_file.h"
#include "sa_rl/common/error.h"
#include "tool_runner.h"

namespace sa_rl::test {
namespace {

using algorithms::OffPolicyTrainer;
using algorithms::OnPolicyTrainer;
using algorithms::Trainer;
using algorithms::TrainerSetup;
using algorithms::TrainerState;

// One run of the table: the registry's algorithm, its task and settings, and the hash the
// pre-redesign learner path gave on an AVX-512 build (commit 463a2c7's learners, driven as its
// learner node drove them: golden_runs.h). An algorithm added after the redesign has no such
// path (direct = false): its hash is the one its trainer gave when it was added.
struct GoldenRun {
  std::string label, algorithm, task, yaml;
  uint64_t hash;
  bool direct = true;
};

const std::string kDqnEps = "robust_eps: 0.1\neps_start_steps: 64\neps_ramp_steps: 64\n";

std::vector<GoldenRun> golden_table() {
  return {
      {"ppo", "ppo", kGoldenTask, golden_ppo_yaml(""), 0x84ec05040edbc3d4ULL},
      {"sa_ppo_sgld", "sa_ppo", kGoldenTask, golden_ppo_yaml("sgld"), 0xbf5e48c44a461400ULL},
      {"sa_ppo_convex", "sa_ppo", kGoldenTask, golden_ppo_yaml("convex"), 0xb0659b071cb6a094ULL},
      {"atla_ppo", "atla_ppo", kGoldenTask, golden_atla_yaml(false), 0x4a0bf4437187bd33ULL},
      {"atla_sa_ppo_sgld", "atla_sa_ppo", kGoldenTask, golden_atla_yaml(true), 0xbb5e19f3c2beb7daULL},
      {"ddpg", "ddpg", kGoldenTask, golden_ddpg_yaml(""), 0xeb8825ba66bc3e6eULL},
      {"sa_ddpg_sgld", "sa_ddpg", kGoldenTask, golden_ddpg_yaml("sgld"), 0x54f9f85a4c719687ULL},
      {"sa_ddpg_convex", "sa_ddpg", kGoldenTask, golden_ddpg_yaml("convex"),
       0xe872045a79afe9ccULL},
      {"dqn", "dqn", kGoldenGame, golden_dqn_yaml(""), 0xa0b4932b93b3feb2ULL},
      {"adv_dqn", "dqn", kGoldenGame, golden_dqn_yaml("adv_train_ratio: 0.5\n" + kDqnEps),
       0x86ee3d8541040da2ULL},
      {"sa_dqn_convex", "sa_dqn", kGoldenGame, golden_dqn_yaml("regularizer: convex\n" + kDqnEps),
       0xa313365489efad69ULL},
      {"sa_dqn_pgd", "sa_dqn", kGoldenGame,
       golden_dqn_yaml("regularizer: pgd\nkappa: 1\nhinge_c: 100\n" + kDqnEps),
       0x14c94d5a464e86b4ULL},
      // Added with PA-ATLA (its hash recorded then, at the commit that added it).
      {"pa_atla_ppo_sgld", "pa_atla_ppo", kGoldenTask, golden_pa_atla_yaml(), 0x1789f032790dd3f0ULL,
       false},
      // Added with WocaR-PPO (its hash recorded then, at the commit that added it).
      {"wocar_ppo", "wocar_ppo", kGoldenTask, golden_wocar_yaml(), 0xb8def677998f1eeeULL,
       false},
      // Added with the recurrent policies (their hashes recorded then, at the commit that added
      // them).
      {"ppo_lstm", "ppo_lstm", kGoldenTask, golden_ppo_lstm_yaml(false), 0xe26f802338e2663dULL, false},
      {"sa_ppo_lstm_sgld", "sa_ppo_lstm", kGoldenTask, golden_ppo_lstm_yaml(true), 0x4922ca11ae2e18ddULL, false},
      {"atla_ppo_lstm", "atla_ppo_lstm", kGoldenTask, golden_atla_lstm_yaml(false), 0xbc303cc211fe9cc5ULL,
       false},
      {"atla_sa_ppo_lstm_sgld", "atla_sa_ppo_lstm", kGoldenTask, golden_atla_lstm_yaml(true),
       0xc4cb1e89ad6991f0ULL, false},
  };
}

uint64_t direct_hash(const GoldenRun& r) {
  if (r.algorithm == "ppo" || r.algorithm == "sa_ppo") return golden_ppo_direct(r.yaml);
  if (r.algorithm == "atla_ppo" || r.algorithm == "atla_sa_ppo") return golden_atla_direct(r.yaml);
  return golden_off_policy_direct(r.algorithm, r.task, r.yaml);
}

TrainerSetup setup_of(const GoldenRun& r) {
  TrainerSetup s;
  s.env = r.task;
  s.config = ConfigNode::from_string(r.yaml, r.label + ".yaml");
  s.seed = kGoldenSeed;
  s.iterations = kGoldenIterations;
  return s;
}

// The largest difference of the policy networks' parameters.
double max_difference(const TrainerState& a, const TrainerState& b) {
  const std::vector<float>& x = a.networks.at("policy").network.parameters();
  const std::vector<float>& y = b.networks.at("policy").network.parameters();
  double d = x.size() == y.size() ? 0.0 : 1e9;
  for (size_t k = 0; k < x.size() && k < y.size(); ++k)
    d = std::max(d, static_cast<double>(std::abs(x[k] - y[k])));
  return d;
}

// Part of a golden run: two on-policy iterations, or 128 off-policy env steps.
void run_part(GoldenActor& actor, Trainer& trainer) {
  if (auto* on = dynamic_cast<OnPolicyTrainer*>(&trainer)) {
    actor.run_on_policy(*on, 2);
  } else {
    actor.run_off_policy(dynamic_cast<OffPolicyTrainer&>(trainer), 128);
  }
}

TEST(Trainer, EveryRegisteredAlgorithmHasAGoldenRun) {
  std::set<std::string> covered;
  for (const GoldenRun& r : golden_table()) covered.insert(r.algorithm);
  for (const algorithms::AlgorithmInfo& a : algorithms::trainer_registry())
    EXPECT_TRUE(covered.count(a.name)) << a.name << " has no golden run";
}

// The trainers give the learner path's parameters bit for bit, and (on the ISA and with the
// build flags the hashes were recorded with: SA_RL_GOLDEN_FLAGS, the Release build) the hashes
// of the commit before the redesign.
TEST(Trainer, FixedSeedTrainingsGiveThePreRedesignParameters) {
  for (const GoldenRun& r : golden_table()) {
    SCOPED_TRACE(r.label);
    auto trainer = algorithms::make_trainer(r.algorithm, setup_of(r));
    EXPECT_EQ(trainer->name(), r.label);
    GoldenActor(r.task).run(*trainer);
    const uint64_t through_trainer = checkpoint_hash(trainer->checkpoint());
    if (r.direct) {
      EXPECT_EQ(through_trainer, direct_hash(r));
    } else {  // no other path: the same run again gives the same parameters
      auto again = algorithms::make_trainer(r.algorithm, setup_of(r));
      GoldenActor(r.task).run(*again);
      EXPECT_EQ(checkpoint_hash(again->checkpoint()), through_trainer);
    }
#if defined(__AVX512F__) && defined(SA_RL_GOLDEN_FLAGS)
    EXPECT_EQ(through_trainer, r.hash) << std::hex << through_trainer;
#endif
  }
}

// Saved half-way to disk, read back into a new trainer, trained on: the uninterrupted run's
// parameters (replay, priorities, limiter, optimizers, filters, reward filters included).
TEST(Trainer, ResumeFromACheckpointContinuesTheSameRun) {
  const ScratchDir scratch("trainer_resume");
  for (const GoldenRun& r : golden_table()) {
    SCOPED_TRACE(r.label);
    const std::string dir = (scratch.path() / r.label).string();
    auto whole = algorithms::make_trainer(r.algorithm, setup_of(r));
    auto first = algorithms::make_trainer(r.algorithm, setup_of(r));
    auto second = algorithms::make_trainer(r.algorithm, setup_of(r));
    // One actor throughout (its env and random streams go on), the learner replaced midway.
    GoldenActor uninterrupted(r.task), interrupted(r.task);
    uninterrupted.run(*whole);
    run_part(interrupted, *first);
    algorithms::write_trainer_state(dir, first->checkpoint());
    second->restore(algorithms::read_trainer_state(dir, second->checkpoint()));
    EXPECT_EQ(second->progress().env_steps, first->progress().env_steps);
    EXPECT_EQ(second->progress().version, first->progress().version);
    interrupted.run(*second);
    if (second->policy_kind() != algorithms::PolicyKind::kQNetwork) {
      EXPECT_EQ(checkpoint_hash(second->checkpoint()), checkpoint_hash(whole->checkpoint()));
    } else {
      // DQN's dueling head is trained in parameters of its own, and the checkpoint keeps the
      // network they map to: resumed, the head is read back from it (its advantage weights
      // centred), which changes nothing but the rounding of what follows.
      EXPECT_LT(max_difference(second->checkpoint(), whole->checkpoint()), 1e-4);
      EXPECT_NE(max_difference(first->checkpoint(), whole->checkpoint()), 0.0);
    }
  }
}

TEST(Trainer, ACheckpointOfAnotherAlgorithmOrTaskIsRefusedAndChangesNothing) {
  const ScratchDir scratch("trainer_refuse");
  const std::vector<GoldenRun> table = golden_table();
  const std::string dir = (scratch.path() / "ppo").string();
  auto ppo = algorithms::make_trainer("ppo", setup_of(table[0]));
  algorithms::write_trainer_state(dir, ppo->checkpoint());
  auto sgld = algorithms::make_trainer("sa_ppo", setup_of(table[1]));
  const uint64_t before = checkpoint_hash(sgld->checkpoint());
  EXPECT_NE(input_error_of([&] {
              sgld->restore(algorithms::read_trainer_state(dir, sgld->checkpoint()));
            }).find("a checkpoint of ppo, this learner runs sa_ppo_sgld"),
            std::string::npos);
  EXPECT_EQ(checkpoint_hash(sgld->checkpoint()), before);
  auto atla = algorithms::make_trainer("atla_ppo", setup_of(table[3]));
  EXPECT_NE(input_error_of([&] {
              atla->restore(algorithms::read_trainer_state(dir, atla->checkpoint()));
            }).find("adversary: missing"),
            std::string::npos);
  // A damaged optimizer file names itself.
  write_file_atomically(dir + "/optimizer.json", "{\"policy\": {\"steps\": 1}}");
  EXPECT_NE(input_error_of([&] {
              ppo->restore(algorithms::read_trainer_state(dir, ppo->checkpoint()));
            }).find("optimizer.json"),
            std::string::npos);
}

// An optimizer state of the wrong size is refused naming its entry, and the trainer keeps what
// it had: every family checks the optimizers before it replaces a network.
TEST(Trainer, AnOptimizerOfTheWrongSizeIsRefusedAndChangesNothing) {
  const ScratchDir scratch("trainer_optimizer_size");
  for (const GoldenRun& r : golden_table()) {
    SCOPED_TRACE(r.label);
    const std::string dir = (scratch.path() / r.label).string();
    auto trained = algorithms::make_trainer(r.algorithm, setup_of(r));
    GoldenActor actor(r.task);
    run_part(actor, *trained);
    algorithms::write_trainer_state(dir, trained->checkpoint());
    nlohmann::json optimizer = nlohmann::json::parse(read_file(dir + "/optimizer.json"));
    ASSERT_FALSE(optimizer.empty());
    const std::string last = std::prev(optimizer.end()).key();  // restored after the others
    optimizer[last]["m"].erase(optimizer[last]["m"].size() - 1);
    optimizer[last]["v"].erase(optimizer[last]["v"].size() - 1);
    write_file_atomically(dir + "/optimizer.json", optimizer.dump());
    auto fresh = algorithms::make_trainer(r.algorithm, setup_of(r));
    const uint64_t before = checkpoint_hash(fresh->checkpoint());
    EXPECT_NE(input_error_of([&] {
                fresh->restore(algorithms::read_trainer_state(dir, fresh->checkpoint()));
              }).find("optimizer.json: " + last + ": optimizer moments of the wrong size"),
              std::string::npos);
    EXPECT_EQ(checkpoint_hash(fresh->checkpoint()), before);
    EXPECT_EQ(fresh->progress().env_steps, 0u);
  }
}

// A recurrent trainer's checkpoint, as the evaluator and the tools read it: the recurrent kind,
// mean and value; its policy file under another kind is refused naming the file. Its config
// refuses minibatches (each epoch is one full-batch step) and the convex regularizer.
TEST(Trainer, RecurrentCheckpointsReadAsRecurrentPolicies) {
  const ScratchDir scratch("trainer_recurrent");
  for (const GoldenRun& r : golden_table()) {
    if (r.algorithm != "ppo_lstm") continue;
    auto trainer = algorithms::make_trainer(r.algorithm, setup_of(r));
    GoldenActor(r.task).run_on_policy(dynamic_cast<OnPolicyTrainer&>(*trainer), 1);
    const std::string dir = (scratch.path() / "ppo_lstm").string();
    algorithms::write_trainer_state(dir, trainer->checkpoint());
    const algorithms::Checkpoint c = algorithms::read_checkpoint(dir);
    EXPECT_EQ(c.policy.kind, algorithms::PolicyKind::kRecurrentGaussian);
    ASSERT_TRUE(c.policy.policy.recurrent.has_value());
    ASSERT_TRUE(c.policy.recurrent_value.has_value());
    EXPECT_EQ(nn::recurrent_parameters(*c.policy.policy.recurrent),
              nn::recurrent_parameters(trainer->snapshot().policy.recurrent.value()));
    EXPECT_TRUE(c.policy.policy.observation_filter->frozen());
    nlohmann::json state = nlohmann::json::parse(read_file(dir + "/state.json"));
    EXPECT_EQ(state["policy_kind"], "recurrent_gaussian");
    state["policy_kind"] = "gaussian";
    write_file_atomically(dir + "/state.json", state.dump());
    EXPECT_NE(input_error_of([&] { algorithms::read_checkpoint(dir); })
                  .find("policy.json: a recurrent network for a gaussian policy"),
              std::string::npos);

    TrainerSetup s = setup_of(r);
    s.config = ConfigNode::from_string(r.yaml + "minibatches: 4\n", "lstm.yaml");
    EXPECT_NE(input_error_of([&] { algorithms::make_trainer("ppo_lstm", s); })
                  .find("lstm.yaml: minibatches: recurrent PPO takes one full-batch step"),
              std::string::npos);
    s.config = ConfigNode::from_string(r.yaml + "regularizer: convex\n", "lstm.yaml");
    EXPECT_NE(input_error_of([&] { algorithms::make_trainer("sa_ppo_lstm", s); })
                  .find("convex is not available for recurrent policies"),
              std::string::npos);
    s.config = ConfigNode::from_string(r.yaml, "lstm.yaml");
    EXPECT_NE(input_error_of([&] { algorithms::make_trainer("sa_ppo_lstm", s); })
                  .find("algorithm sa_ppo_lstm needs sgld"),
              std::string::npos);
  }
}

TEST(TrainerRegistry, NamesEachAlgorithmItsFamilyAndPolicyKind) {
  using algorithms::Family;
  using algorithms::PolicyKind;
  EXPECT_EQ(algorithms::find_algorithm("ppo", "x").family, Family::kOnPolicy);
  EXPECT_EQ(algorithms::find_algorithm("atla_sa_ppo", "x").family, Family::kOnPolicy);
  EXPECT_EQ(algorithms::find_algorithm("sa_ddpg", "x").policy_kind, PolicyKind::kDeterministic);
  EXPECT_EQ(algorithms::find_algorithm("sa_dqn", "x").policy_kind, PolicyKind::kQNetwork);
  EXPECT_EQ(algorithms::policy_kind_of_trained("adv_dqn", "x"), PolicyKind::kQNetwork);
  EXPECT_EQ(algorithms::policy_kind_of_trained("atla_sa_ppo_sgld", "x"), PolicyKind::kGaussian);
  const std::string e = input_error_of([] { algorithms::find_algorithm("foo", "~algorithm"); });
  EXPECT_NE(e.find("~algorithm: unknown algorithm 'foo' (expected ppo, sa_ppo"), std::string::npos)
      << e;
  EXPECT_NE(e.find("dqn or sa_dqn)"), std::string::npos) << e;
  EXPECT_NE(input_error_of([] { algorithms::policy_kind_of_trained("sa_foo", "w"); }).find("w:"),
            std::string::npos);
  for (const algorithms::AlgorithmInfo& a : algorithms::trainer_registry())
    for (const std::string& trained : a.trained_names)
      EXPECT_EQ(algorithms::policy_kind_of_trained(trained, "x"), a.policy_kind) << trained;
}

// Every config the package ships for an on-policy algorithm (config/<its config dir>/*.yaml)
// builds its trainer on its task: a renamed key or a value out of range fails here, not in a
// user's launch. (The off-policy ones are read by their rostests and reproduce scripts; their
// trainers allocate the full replay buffer.)
TEST(TrainerRegistry, EveryShippedOnPolicyConfigBuildsItsTrainer) {
  namespace fs = std::filesystem;
  int configs = 0;
  for (const algorithms::AlgorithmInfo& a : algorithms::trainer_registry()) {
    if (a.family != algorithms::Family::kOnPolicy) continue;
    const fs::path root = fs::path(SA_RL_SOURCE_DIR) / "config";
    ASSERT_TRUE(fs::is_directory(root / a.config_dir)) << a.config_dir;
    // Its config directory, and those of its other solvers (train.launch's ALGO_SOLVER).
    std::set<fs::path> files;
    for (const std::string& d : {a.config_dir, a.name + "_sgld", a.name + "_convex"}) {
      if (!fs::is_directory(root / d)) continue;
      for (const auto& entry : fs::directory_iterator(root / d)) files.insert(entry.path());
    }
    for (const fs::path& path : files) {
      const fs::directory_entry entry(path);
      if (entry.path().extension() != ".yaml") continue;
      SCOPED_TRACE(entry.path().string());
      TrainerSetup s;
      s.env = entry.path().stem().string();
      s.config = ConfigNode::load_file(entry.path().string());
      s.iterations = 1;
      EXPECT_NO_THROW(a.make(s));
      ++configs;
    }
  }
  EXPECT_GE(configs, 18);
}

TEST(TrainerRegistry, AConfigThatContradictsTheAlgorithmIsRefusedNamingTheKey) {
  TrainerSetup s = setup_of(golden_table()[1]);  // an sgld config
  EXPECT_NE(input_error_of([&] { algorithms::make_trainer("ppo", s); })
                .find("sa_ppo_sgld.yaml: regularizer: algorithm ppo trains without one; use sa_ppo"),
            std::string::npos);
  for (const GoldenRun& r : golden_table()) {
    if (r.algorithm != "pa_atla_ppo") continue;
    // A PA-ATLA config (adversary_kind: paad) given to ATLA.
    EXPECT_NE(input_error_of([&] { algorithms::make_trainer("atla_sa_ppo", setup_of(r)); })
                  .find("adversary_kind: algorithm atla_sa_ppo trains sa_rl's adversary"),
              std::string::npos);
  }
  s = setup_of(golden_table()[0]);
  s.iterations = 0;
  EXPECT_NE(input_error_of([&] { algorithms::make_trainer("ppo", s); }).find("~iterations"),
            std::string::npos);
  s = setup_of(golden_table()[5]);  // DDPG on a continuous task, asked to run DQN
  s.config.reset();
  EXPECT_NE(input_error_of([&] { algorithms::make_trainer("dqn", s); })
                .find("needs a task with discrete actions"),
            std::string::npos);
}

TEST(TrainerState, MissingEntriesAreNamedWithTheirFile) {
  const ScratchDir scratch("trainer_state");
  const std::string dir = (scratch.path() / "c").string();
  EXPECT_NE(input_error_of([&] { algorithms::read_trainer_state(dir, {}); })
                .find("not a directory"),
            std::string::npos);
  TrainerState s;
  s.state = {{"version", 3}};
  s.files["notes.txt"] = "x";
  algorithms::write_trainer_state(dir, s);
  TrainerState layout;
  layout.files["notes.txt"];
  layout.files["absent.bin"];
  const TrainerState back = algorithms::read_trainer_state(dir, layout);
  EXPECT_EQ(back.unsigned_field("version"), 3u);
  EXPECT_EQ(back.file("notes.txt"), "x");
  EXPECT_NE(input_error_of([&] { back.file("absent.bin"); }).find(dir + "/absent.bin: missing"),
            std::string::npos);
  layout.networks["policy"];
  EXPECT_NE(input_error_of([&] { algorithms::read_trainer_state(dir, layout); })
                .find(dir + "/policy.json: missing"),
            std::string::npos);
}

}  // namespace
}  // namespace sa_rl::test
