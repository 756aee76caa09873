// rostest: the graph under faults. The test starts the real node executables itself (each test
// in its own namespace), kills some with SIGKILL mid-run, restarts them, and checks the
// messages: exact step counts, no spliced or stale steps, bounded recovery times, no result
// claiming an attack that did not happen, hostile input counted and survived.
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "child_process.h"
#include "diagnostic_msgs/DiagnosticArray.h"
#include "sa_rl/ActorStatus.h"
#include "sa_rl/Certify.h"
#include "sa_rl/LoadCheckpoint.h"
#include "sa_rl/Perturb.h"
#include "sa_rl/PolicyParams.h"
#include "sa_rl/Rollout.h"
#include "sa_rl/Auth.h"
#include "sa_rl/SaveCheckpoint.h"
#include "sa_rl/TrainStats.h"
#include "sa_rl/algorithms/checkpoint.h"
#include "sa_rl/algorithms/collectors.h"
#include "sa_rl/algorithms/prioritized_replay.h"
#include "sa_rl/algorithms/trainer.h"
#include "sa_rl/common/atomic_file.h"
#include "sa_rl/envs/vector_env.h"
#include "sa_rl/ros/conversions.h"
#include "signed.h"

namespace sa_rl::ros_bridge {
namespace {

using Clock = std::chrono::steady_clock;
using test::ChildProcess;
namespace fs = std::filesystem;

double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

std::string source(const std::string& relative) {
  return std::string(SA_RL_SOURCE_DIR) + "/" + relative;
}

// argv for a node executable in namespace `ns` with private parameters.
std::vector<std::string> node(const char* executable, const std::string& ns,
                              const std::string& name,
                              const std::map<std::string, std::string>& params) {
  std::vector<std::string> argv{executable, "__ns:=" + ns, "__name:=" + name};
  for (const auto& [k, v] : params) argv.push_back("_" + k + ":=" + v);
  return argv;
}

// Everything the graph in one namespace says, with arrival times.
struct Monitor {
  explicit Monitor(const std::string& ns) : nh(ns) {
    stats_sub =
        nh.subscribe<TrainStats>("train_stats", 1000, [this](const TrainStats::ConstPtr& m) {
          std::lock_guard<std::mutex> lock(mutex);
          stats.push_back({Clock::now(), *m});
        });
    policy_sub = nh.subscribe<PolicyParams>("policy", 100, [this](const PolicyParams::ConstPtr& m) {
      std::lock_guard<std::mutex> lock(mutex);
      policies.push_back({Clock::now(), m->learner_epoch, m->version});
    });
    rollout_sub = nh.subscribe<Rollout>("rollouts", 10000, [this](const Rollout::ConstPtr& m) {
      std::lock_guard<std::mutex> lock(mutex);
      rollouts.push_back({Clock::now(), m->actor_id, m->actor_epoch, m->sequence, m->learner_epoch,
                          m->policy_version, m->perturbed});
      last_rollout = m;
    });
    diagnostics_sub = ros::NodeHandle().subscribe<diagnostic_msgs::DiagnosticArray>(
        "/diagnostics", 1000, [this](const diagnostic_msgs::DiagnosticArray::ConstPtr& m) {
          std::lock_guard<std::mutex> lock(mutex);
          for (const auto& status : m->status) {
            for (const auto& kv : status.values) diagnostics[status.name][kv.key] = kv.value;
          }
        });
  }
  struct Stat {
    Clock::time_point at;
    TrainStats msg;
  };
  struct Policy {
    Clock::time_point at;
    uint64_t learner_epoch, version;
  };
  struct Chunk {
    Clock::time_point at;
    uint32_t actor;
    uint64_t epoch, sequence, learner_epoch, version;
    std::vector<uint8_t> perturbed;
  };
  // Waits until `done()` (called with the lock held) or `seconds` pass.
  bool wait(double seconds, const std::function<bool()>& done) {
    const auto start = Clock::now();
    while (since(start) < seconds) {
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (done()) return true;
      }
      ros::WallDuration(0.01).sleep();
    }
    std::lock_guard<std::mutex> lock(mutex);
    return done();
  }
  uint64_t last_iteration() const { return stats.empty() ? 0 : stats.back().msg.iteration; }
  // A value a node of this namespace reports on /diagnostics, as a number (0 if not seen);
  // the caller holds `mutex`.
  double value(const std::string& node, const std::string& key) const {
    for (const auto& [name, values] : diagnostics) {
      if (name.find(node) == std::string::npos) continue;
      auto it = values.find(key);
      if (it != values.end()) return std::stod(it->second);
    }
    return 0;
  }

  long count(const std::string& node, const std::string& key) const {
    return static_cast<long>(value(node, key));
  }

  ros::NodeHandle nh;
  std::mutex mutex;
  std::vector<Stat> stats;
  std::vector<Policy> policies;
  std::vector<Chunk> rollouts;
  Rollout::ConstPtr last_rollout;
  std::map<std::string, std::map<std::string, std::string>> diagnostics;
  // Last, so destroyed first: a callback under way finishes before the data it fills goes
  // (ASan found one pushing into a destroyed vector after a test's end).
  ros::Subscriber stats_sub, policy_sub, rollout_sub, diagnostics_sub;
};

// Every (actor, epoch) stream numbers its chunks consecutively as this subscriber saw them. A
// (re)started actor's first chunks can precede this monitor's connection to its new publisher
// (ROS delivers nothing before the connection; the learner's own is waited for), so a stream may
// be first seen past 0 (seen on a loaded CI machine: first at 5), but never with a gap after.
void expect_unspliced_streams(const std::vector<Monitor::Chunk>& rollouts) {
  std::map<std::pair<uint32_t, uint64_t>, uint64_t> next;
  for (const Monitor::Chunk& c : rollouts) {
    auto it = next.find({c.actor, c.epoch});
    if (it != next.end()) {
      EXPECT_EQ(c.sequence, it->second) << "actor " << c.actor << " epoch " << c.epoch;
    }
    next[{c.actor, c.epoch}] = c.sequence + 1;
  }
}

void expect_exact_steps(const std::vector<Monitor::Stat>& stats, long steps_per_iteration) {
  for (const Monitor::Stat& s : stats) {
    EXPECT_EQ(s.msg.env_steps, s.msg.iteration * static_cast<uint64_t>(steps_per_iteration))
        << "iteration " << s.msg.iteration;
  }
}

std::map<std::string, std::string> learner_params(int iterations, long steps) {
  return {{"env", "Hopper-v3"},
          {"config", source("config/ppo/Hopper-v3.yaml")},
          {"iterations", std::to_string(iterations)},
          {"steps_per_iteration", std::to_string(steps)},
          {"stall_timeout", "3.0"},
          {"actor_timeout", "1.0"}};
}

std::map<std::string, std::string> actor_params(int id, const std::string& env = "Hopper-v3") {
  return {{"env", env},
          {"envs", "4"},
          {"seed", std::to_string(id + 1)},
          {"actor_id", std::to_string(id)},
          {"chunk_steps", "16"}};
}

constexpr long kSteps = 4096;

// The quick task, for the tests that need many iterations rather than long ones.
std::map<std::string, std::string> pendulum_learner_params(int iterations) {
  auto params = learner_params(iterations, 1024);
  params["env"] = "InvertedPendulum-v2";
  params["config"] = source("config/ppo/InvertedPendulum-v2.yaml");
  return params;
}

TEST(Faults, AnActorKilledMidIterationLeavesExactIterationsAndARestartRejoins) {
  const std::string ns = "/actor_death";
  Monitor m(ns);
  ChildProcess learner(node(LEARNER_NODE, ns, "learner", learner_params(14, kSteps)),
                       "death_learner");
  ChildProcess actor0(node(ACTOR_NODE, ns, "actor0", actor_params(0)), "death_actor0");
  auto actor1 = std::make_unique<ChildProcess>(node(ACTOR_NODE, ns, "actor1", actor_params(1)),
                                               "death_actor1");
  // Both actors in the iteration, then a kill right after one of actor 1's chunks: it owes most
  // of its grant.
  ASSERT_TRUE(m.wait(60, [&] { return !m.stats.empty() && m.stats.back().msg.actors == 2; }))
      << "two actors never shared an iteration";
  uint64_t killed_during = 0, dead_epoch = 0;
  ASSERT_TRUE(m.wait(30, [&] {
    const uint64_t done = m.last_iteration();
    // Chunks of version `done` belong to iteration done + 1, the one in progress.
    for (auto it = m.rollouts.rbegin(); it != m.rollouts.rend(); ++it) {
      if (it->version < done) break;
      if (it->actor == 1 && it->version == done) {
        killed_during = done + 1;
        dead_epoch = it->epoch;
        return true;
      }
    }
    return false;
  }));
  actor1->kill();
  const auto killed_at = Clock::now();
  actor1->wait(5);
  // The iteration completes from actor 0 alone within stall_timeout + 2 s.
  ASSERT_TRUE(m.wait(3.0 + 2.0 + 2.0, [&] { return m.last_iteration() >= killed_during; }));
  double completed_after = 0;
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    for (const auto& s : m.stats) {
      if (s.msg.iteration == killed_during) {
        completed_after = std::chrono::duration<double>(s.at - killed_at).count();
        EXPECT_GE(s.msg.regrants, 1u) << "the kill landed mid-iteration";
      }
    }
  }
  EXPECT_LE(completed_after, 3.0 + 2.0);
  std::printf("iteration %lu completed %.2f s after actor 1 was killed\n",
              static_cast<unsigned long>(killed_during), completed_after);
  // Restart with the same id: it rejoins (its first chunk used) within 5 s.
  const auto restarted_at = Clock::now();
  actor1 = std::make_unique<ChildProcess>(node(ACTOR_NODE, ns, "actor1", actor_params(1)),
                                          "death_actor1b");
  double rejoined_after = -1;
  ASSERT_TRUE(m.wait(10, [&] {
    for (const auto& c : m.rollouts) {
      if (c.actor == 1 && c.epoch != dead_epoch && c.at > restarted_at) {
        rejoined_after = std::chrono::duration<double>(c.at - restarted_at).count();
        return true;
      }
    }
    return false;
  })) << "the restarted actor sent nothing";
  EXPECT_LE(rejoined_after, 5.0);
  std::printf("restarted actor 1 rejoined after %.2f s\n", rejoined_after);
  ASSERT_TRUE(m.wait(120, [&] { return m.last_iteration() >= 14; })) << "training did not finish";
  std::lock_guard<std::mutex> lock(m.mutex);
  expect_exact_steps(m.stats, kSteps);
  expect_unspliced_streams(m.rollouts);
  EXPECT_EQ(m.stats.back().msg.actors, 2u) << "both actors in the last iteration";
}

TEST(Faults, AKilledLearnerResumesLosingAtMostOneIterationAndActorsFollow) {
  const std::string ns = "/learner_death";
  const fs::path dir = fs::temp_directory_path() / ("sa_rl_faults_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  Monitor m(ns);
  auto params = learner_params(10, kSteps);
  params["checkpoint_dir"] = dir.string();
  auto learner =
      std::make_unique<ChildProcess>(node(LEARNER_NODE, ns, "learner", params), "resume_learner");
  ChildProcess actor0(node(ACTOR_NODE, ns, "actor0", actor_params(0)), "resume_actor0");
  ChildProcess actor1(node(ACTOR_NODE, ns, "actor1", actor_params(1)), "resume_actor1");
  ASSERT_TRUE(m.wait(90, [&] { return m.last_iteration() >= 3; }));
  // The services write and read only under ~checkpoint_dir.
  SaveCheckpoint save;
  save.request.path = (dir / "snapshots" / "early").string();
  ASSERT_TRUE(test::signed_call(ns + "/save_checkpoint", save));
  EXPECT_TRUE(save.response.ok) << save.response.error;
  EXPECT_TRUE(fs::exists(dir / "snapshots" / "early" / "state.json"));
  save.request.path = (dir / ".." / ("sa_rl_outside_" + std::to_string(::getpid()))).string();
  ASSERT_TRUE(test::signed_call(ns + "/save_checkpoint", save));
  EXPECT_FALSE(save.response.ok);
  EXPECT_NE(save.response.error.find("not under ~checkpoint_dir"), std::string::npos);
  EXPECT_FALSE(fs::exists(save.request.path));
  LoadCheckpoint load;
  load.request.path = "/etc";
  ASSERT_TRUE(test::signed_call(ns + "/load_checkpoint", load));
  EXPECT_FALSE(load.response.ok);
  ros::WallDuration(0.3).sleep();  // into the next iteration
  learner->kill();
  learner->wait(5);
  uint64_t reached, old_epoch;
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    reached = m.last_iteration();
    old_epoch = m.policies.back().learner_epoch;
  }
  params["resume"] = "true";
  const auto restarted_at = Clock::now();
  learner =
      std::make_unique<ChildProcess>(node(LEARNER_NODE, ns, "learner", params), "resume_learner2");
  uint64_t new_epoch = 0;
  ASSERT_TRUE(m.wait(20, [&] {
    for (const auto& p : m.policies)
      if (p.learner_epoch != old_epoch) new_epoch = p.learner_epoch;
    return new_epoch != 0;
  }));
  // Actors follow: their chunks carry the new learner epoch within 5 s of its first policy.
  double followed_after = -1;
  ASSERT_TRUE(m.wait(10, [&] {
    Clock::time_point first_policy{};
    for (const auto& p : m.policies)
      if (p.learner_epoch == new_epoch) {
        first_policy = p.at;
        break;
      }
    for (const auto& c : m.rollouts)
      if (c.learner_epoch == new_epoch) {
        followed_after = std::chrono::duration<double>(c.at - first_policy).count();
        return true;
      }
    return false;
  }));
  EXPECT_LE(followed_after, 5.0);
  ASSERT_TRUE(m.wait(90, [&] { return m.last_iteration() >= 10; }));
  std::lock_guard<std::mutex> lock(m.mutex);
  // The first iteration after the restart: at most one iteration redone.
  uint64_t first_after = 0;
  for (const auto& s : m.stats)
    if (s.at > restarted_at) {
      first_after = s.msg.iteration;
      break;
    }
  EXPECT_GE(first_after, reached) << "more than one iteration lost";
  EXPECT_LE(first_after, reached + 1);
  std::printf(
      "killed after iteration %lu; resumed with iteration %lu; actors followed %.2f s after "
      "the new learner's first policy (%.2f s after its start)\n",
      static_cast<unsigned long>(reached), static_cast<unsigned long>(first_after), followed_after,
      since(restarted_at));
  expect_exact_steps(m.stats, kSteps);
  // The training curve in the checkpoint spans the kill: iterations 1..10 once each, in order
  // (the redone iteration replaces the lost one), steps exact, training time never going back.
  {
    const fs::path curve = dir / "train_stats.csv";
    std::string text;
    for (int i = 0; i < 100; ++i) {  // the last checkpoint is written just after the last stats
      std::ifstream in(curve);
      std::getline(in, text, '\0');
      if (text.find("\n10,") != std::string::npos) break;
      ros::WallDuration(0.1).sleep();
    }
    std::istringstream lines(text);
    std::string line;
    std::getline(lines, line);
    EXPECT_EQ(line + "\n", algorithms::train_stats_csv_header());
    uint64_t expected = 1;
    double last_seconds = 0;
    while (std::getline(lines, line)) {
      std::vector<std::string> cells;
      std::istringstream row(line);
      for (std::string cell; std::getline(row, cell, ',');) cells.push_back(cell);
      ASSERT_GE(cells.size(), 4u) << line;
      EXPECT_EQ(std::stoull(cells[0]), expected) << line;
      EXPECT_EQ(std::stoull(cells[2]), expected * kSteps) << line;
      EXPECT_GE(std::stod(cells[3]), last_seconds) << line;
      last_seconds = std::stod(cells[3]);
      ++expected;
    }
    EXPECT_EQ(expected, 11u) << text;
  }
  // What a checkpoint every iteration costs, as a share of the iteration (README "Faults").
  double checkpoint = 0, write = 0, iteration = 0;
  int n = 0;
  for (size_t i = 1; i < m.stats.size(); ++i) {
    if (m.stats[i].msg.iteration != m.stats[i - 1].msg.iteration + 1 || m.stats[i].msg.regrants)
      continue;
    iteration += std::chrono::duration<double>(m.stats[i].at - m.stats[i - 1].at).count();
    checkpoint += m.stats[i].msg.checkpoint_seconds;
    write += m.stats[i].msg.checkpoint_write_seconds;
    ++n;
  }
  ASSERT_GT(n, 0);
  EXPECT_GT(write, 0.0) << "checkpoints were written";
  std::printf(
      "checkpoint every iteration: %.2f ms of a %.0f ms iteration on the training thread "
      "(%.2f%%), %.1f ms written in the background\n",
      1e3 * checkpoint / n, 1e3 * iteration / n, 100 * checkpoint / iteration, 1e3 * write / n);
  learner.reset();  // it may still be writing its last checkpoint
  std::error_code ec;
  fs::remove_all(dir, ec);
}

std::map<std::string, std::string> evaluator_params(const fs::path& out,
                                                    const std::string& attack) {
  return {{"checkpoint", source("test/fixtures/ppo_pendulum")},
          {"env", "InvertedPendulum-v2"},
          {"out", out.string()},
          {"episodes", "30"},
          {"attack", attack},
          {"eps", attack == "none" ? "0.0" : "0.3"},
          {"certify", "false"},
          {"rollout_timeout", "10.0"}};
}

std::map<std::string, std::string> evaluating_actor(const std::string& attack) {
  return {{"env", "InvertedPendulum-v2"},
          {"envs", "1"},
          {"steps_per_version", "1000"},
          {"mode", "streaming"},
          {"learner", "evaluator"},
          {"attack", attack},
          {"eps", attack == "none" ? "0.0" : "0.3"},
          {"deterministic", "true"},
          {"update_filter", "false"},
          {"perturb_timeout", "1.0"},
          {"perturb_retries", "2"},
          {"service_timeout", "1.0"}};
}

// An evaluation in `out` that failed: no summary claiming the run, and failure.json whose
// "failed" names `what`. Returns failure.json (empty if it is missing).
nlohmann::json expect_failure(const fs::path& out, const std::string& what) {
  EXPECT_FALSE(fs::exists(out / "summary.json")) << "a failed evaluation writes no summary";
  if (!fs::exists(out / "failure.json")) {
    ADD_FAILURE() << "no failure.json in " << out;
    return {};
  }
  std::ifstream in(out / "failure.json");
  const nlohmann::json failure = nlohmann::json::parse(in);
  EXPECT_NE(failure.value("failed", std::string()).find(what), std::string::npos)
      << failure.dump();
  return failure;
}

TEST(Faults, AnAdversaryKilledDuringAnAttackedEvaluationGivesNoAttackedSummary) {
  const std::string ns = "/eval_adversary_death";
  const fs::path out =
      fs::temp_directory_path() / ("sa_rl_faults_eval_" + std::to_string(::getpid()));
  fs::remove_all(out);
  Monitor m(ns);
  ChildProcess adversary(node(ADVERSARY_NODE, ns, "adversary", {}), "eval_adversary");
  ChildProcess evaluator(node(EVALUATOR_NODE, ns, "evaluator", evaluator_params(out, "random")),
                         "eval_evaluator");
  ChildProcess actor(node(ACTOR_NODE, ns, "actor0", evaluating_actor("random")), "eval_actor");
  ASSERT_TRUE(m.wait(30, [&] { return m.rollouts.size() >= 20; }));
  adversary.kill();
  const int evaluator_code = evaluator.wait(30);
  EXPECT_EQ(evaluator_code, 3) << "the evaluator must fail (log: " << evaluator.log() << ")";
  EXPECT_EQ(actor.wait(10), 3) << "the actor reports the failure and exits";
  const nlohmann::json failure = expect_failure(out, "actor 0 failed");
  EXPECT_EQ(failure["attack"], "random");
  EXPECT_LT(failure["episodes_done"].get<int>(), 30);
  std::lock_guard<std::mutex> lock(m.mutex);
  for (const auto& c : m.rollouts)
    for (uint8_t p : c.perturbed) EXPECT_EQ(p, 1) << "an attacked rollout with an unperturbed step";
  fs::remove_all(out);
}

// An attack the victim cannot take (rs without a Robust Sarsa critic) is refused with retry
// false: the actor fails its steps at the first refusal instead of asking for ~service_timeout
// (60 s here), and the evaluation writes failure.json naming the reason, never a summary.
TEST(Faults, AnAttackTheAdversaryCannotApplyFailsTheEvaluationAtOnce) {
  const std::string ns = "/eval_inapplicable";
  const fs::path out =
      fs::temp_directory_path() / ("sa_rl_faults_inapplicable_" + std::to_string(::getpid()));
  fs::remove_all(out);
  Monitor m(ns);
  ChildProcess adversary(node(ADVERSARY_NODE, ns, "adversary", {}), "inapplicable_adversary");
  ChildProcess evaluator(node(EVALUATOR_NODE, ns, "evaluator", evaluator_params(out, "rs")),
                         "inapplicable_evaluator");
  auto a = evaluating_actor("rs");
  a["service_timeout"] = "60.0";
  a["perturb_retries"] = "1000";
  ChildProcess actor(node(ACTOR_NODE, ns, "actor0", a), "inapplicable_actor");
  // Well inside the 60 s the retries would take (the nodes' start-up included).
  EXPECT_EQ(evaluator.wait(40), 3) << "the evaluator must fail (log: " << evaluator.log() << ")";
  EXPECT_EQ(actor.wait(10), 3) << actor.output();
  const std::string said = actor.output();
  EXPECT_NE(said.find("it will refuse it again"), std::string::npos) << said;
  EXPECT_EQ(said.find("retry 1 with a new client"), std::string::npos)
      << "a refusal that will come again is not retried: " << said;
  expect_failure(out, "actor 0 failed");
  fs::remove_all(out);
}

TEST(Faults, ARestartedAdversaryIsReconnectedAndTheEvaluationStaysAttacked) {
  const std::string ns = "/eval_adversary_restart";
  const fs::path out =
      fs::temp_directory_path() / ("sa_rl_faults_restart_" + std::to_string(::getpid()));
  fs::remove_all(out);
  Monitor m(ns);
  auto adversary = std::make_unique<ChildProcess>(node(ADVERSARY_NODE, ns, "adversary", {}),
                                                  "restart_adversary");
  auto params = evaluator_params(out, "mad");  // needs the policy: refused until it has it
  params["episodes"] = "4";
  ChildProcess evaluator(node(EVALUATOR_NODE, ns, "evaluator", params), "restart_evaluator");
  auto a = evaluating_actor("mad");
  a["service_timeout"] = "10.0";  // the restart's start-up, as respawn_delay plus a process start
  ChildProcess actor(node(ACTOR_NODE, ns, "actor0", a), "restart_actor");
  ASSERT_TRUE(m.wait(30, [&] { return m.rollouts.size() >= 10; }));
  adversary->kill();
  adversary->wait(5);
  adversary = std::make_unique<ChildProcess>(node(ADVERSARY_NODE, ns, "adversary", {}),
                                             "restart_adversary2");
  EXPECT_EQ(evaluator.wait(60), 0) << evaluator.log();
  ASSERT_TRUE(fs::exists(out / "summary.json")) << "failure: " << fs::exists(out / "failure.json");
  std::ifstream in(out / "summary.json");
  const nlohmann::json summary = nlohmann::json::parse(in);
  EXPECT_EQ(summary["perturb_failures"], 0);
  EXPECT_EQ(summary["perturbed_steps"], summary["env_steps"]);
  EXPECT_EQ(summary["episodes"], 4);
  EXPECT_TRUE(m.wait(5, [&] { return m.count("actor0", "perturb_retries") >= 1; }))
      << "the actor reconnected after a failed call";
  // The part of the calls spent inside roscpp's call is timed, and is within the round trip.
  std::lock_guard<std::mutex> lock(m.mutex);
  const double inside = m.value("actor0", "perturb_service_call_us");
  EXPECT_GT(inside, 0.0);
  EXPECT_LE(inside, m.value("actor0", "perturb_round_trip_us"));
  fs::remove_all(out);
}

TEST(Faults, AnAdversaryKilledDuringAttackedTrainingStopsTheTraining) {
  const std::string ns = "/train_adversary_death";
  Monitor m(ns);
  auto params = pendulum_learner_params(50);
  ChildProcess adversary(node(ADVERSARY_NODE, ns, "adversary", {}), "train_adversary");
  ChildProcess learner(node(LEARNER_NODE, ns, "learner", params), "train_learner");
  auto a = actor_params(0, "InvertedPendulum-v2");
  a["attack"] = "random";
  a["eps"] = "0.1";
  a["perturb_timeout"] = "1.0";
  a["perturb_retries"] = "2";
  a["service_timeout"] = "1.0";
  ChildProcess actor(node(ACTOR_NODE, ns, "actor0", a), "train_actor");
  ASSERT_TRUE(m.wait(60, [&] { return m.last_iteration() >= 2; }));
  adversary.kill();
  EXPECT_EQ(learner.wait(30), 3) << "training stops with an error (log: " << learner.log() << ")";
  EXPECT_EQ(actor.wait(10), 3);
  std::lock_guard<std::mutex> lock(m.mutex);
  EXPECT_LT(m.last_iteration(), 50u);
  for (const auto& c : m.rollouts)
    for (uint8_t p : c.perturbed) EXPECT_EQ(p, 1);
}

TEST(Faults, ASecondActorInAnEvaluationFailsItInsteadOfSplicingItsEpisodes) {
  // Episodes are counted in the order they start, which needs one whole stream: chunks of a
  // second actor (or a lost chunk) end the run with failure.json, never a summary.
  const std::string ns = "/eval_two_actors";
  const fs::path out =
      fs::temp_directory_path() / ("sa_rl_faults_two_" + std::to_string(::getpid()));
  fs::remove_all(out);
  ChildProcess evaluator(node(EVALUATOR_NODE, ns, "evaluator", evaluator_params(out, "none")),
                         "two_evaluator");
  auto a1 = evaluating_actor("none");
  a1["actor_id"] = "1";
  ChildProcess actor0(node(ACTOR_NODE, ns, "actor0", evaluating_actor("none")), "two_actor0");
  ChildProcess actor1(node(ACTOR_NODE, ns, "actor1", a1), "two_actor1");
  EXPECT_EQ(evaluator.wait(60), 3) << "the evaluator must fail (log: " << evaluator.log() << ")";
  expect_failure(out, "a lost chunk or a second actor");
  fs::remove_all(out);
}

// A broken or forged actor under attack: its rollout is well formed, of the evaluator's policy
// version and chunk 0, but one step was not perturbed. The evaluator must not count it as an
// attacked step: the run fails with failure.json naming the unperturbed steps, never a summary.
// (Without the evaluator's check the evaluation waits for more episodes and this test fails.)
TEST(Faults, AnUnperturbedStepUnderAttackFailsTheEvaluation) {
  const std::string ns = "/eval_unperturbed";
  const fs::path out =
      fs::temp_directory_path() / ("sa_rl_faults_unperturbed_" + std::to_string(::getpid()));
  fs::remove_all(out);
  Monitor m(ns);
  ChildProcess evaluator(node(EVALUATOR_NODE, ns, "evaluator", evaluator_params(out, "random")),
                         "unperturbed_evaluator");
  ros::NodeHandle nh(ns);
  ros::Publisher rollouts = nh.advertise<Rollout>("rollouts", 10);
  // The evaluator's policy (latched) says which version to claim.
  ASSERT_TRUE(m.wait(30, [&] { return !m.policies.empty(); })) << evaluator.log();
  const uint64_t version = m.policies.back().version;
  // The monitor's own subscription is one; the rollout is published once, so wait for the
  // evaluator's too (with only the monitor's, the evaluator would never see it).
  ASSERT_TRUE(m.wait(30, [&] { return rollouts.getNumSubscribers() >= 2; }));
  // 8 steps of the committed policy on one pendulum copy, all marked perturbed but the fifth.
  const algorithms::Checkpoint checkpoint =
      algorithms::read_checkpoint(source("test/fixtures/ppo_pendulum"));
  envs::VectorEnv env("InvertedPendulum-v2", 1, 5, 1);
  nn::ObservationFilter filter = *checkpoint.policy.policy.observation_filter;
  filter.set_frozen(true);
  algorithms::RolloutCollector collector(env, filter, 10.0);
  Rng rng(6);
  algorithms::StepChunk chunk = collector.collect_steps(
      {checkpoint.policy.policy.network, checkpoint.policy.policy.log_std},
      *checkpoint.policy.value, 8, rng);
  chunk.perturbed.assign(8, 1);
  chunk.perturbed[4] = 0;
  ChunkOrigin origin;
  origin.actor_id = 0;
  origin.actor_epoch = 99;
  origin.sequence = 0;
  origin.policy_version = version;
  rollouts.publish(test::signed_msg(to_msg(chunk, origin), rollouts.getTopic()));
  EXPECT_EQ(evaluator.wait(30), 3) << "the evaluator must fail (log: " << evaluator.log() << ")";
  const nlohmann::json failure = expect_failure(out, "1 steps of a rollout were not perturbed");
  EXPECT_EQ(failure["perturb_failures"], 1);
  EXPECT_EQ(failure["perturbed_steps"], 7);
  fs::remove_all(out);
}

TEST(Faults, AnAbsentCertifierGivesANullCertificateWithTheReason) {
  const std::string ns = "/no_certifier";
  const fs::path out =
      fs::temp_directory_path() / ("sa_rl_faults_cert_" + std::to_string(::getpid()));
  fs::remove_all(out);
  auto params = evaluator_params(out, "none");
  params["episodes"] = "2";
  params["certify"] = "true";
  params["certify_timeout"] = "2.0";
  ChildProcess evaluator(node(EVALUATOR_NODE, ns, "evaluator", params), "cert_evaluator");
  ChildProcess actor(node(ACTOR_NODE, ns, "actor0", evaluating_actor("none")), "cert_actor");
  const auto start = Clock::now();
  EXPECT_EQ(evaluator.wait(60), 0) << evaluator.log();
  std::printf("evaluation without a certifier ended after %.1f s\n", since(start));
  ASSERT_TRUE(fs::exists(out / "summary.json"));
  std::ifstream in(out / "summary.json");
  const nlohmann::json summary = nlohmann::json::parse(in);
  EXPECT_TRUE(summary["certificate"].is_null());
  EXPECT_NE(summary.value("certificate_error", "").find("did not come up within 2"),
            std::string::npos)
      << summary.dump();
  EXPECT_EQ(summary["perturb_failures"], 0);
  EXPECT_EQ(summary["episodes"], 2);
  fs::remove_all(out);
}

// Off-policy: an actor killed mid-run loses the credit it held; the other actor gets it and the
// run completes at the update ratio, without waiting for the dead one.
TEST(Faults, AKilledOffPolicyActorsCreditGoesToTheOtherAndTheRunCompletes) {
  const std::string ns = "/ddpg_death";
  Monitor m(ns);
  std::map<std::string, std::string> learner = {
      {"algorithm", "ddpg"},
      {"env", "InvertedPendulum-v2"},
      {"config", source("test/fixtures/ddpg_pendulum.yaml")},
      {"total_steps", "12000"},
      {"actor_timeout", "1.0"}};
  auto ddpg_actor = [](int id) {
    auto p = actor_params(id, "InvertedPendulum-v2");
    p["envs"] = "1";
    p["mode"] = "off_policy";
    return p;
  };
  ChildProcess l(node(LEARNER_NODE, ns, "learner", learner), "ddpg_death_learner");
  ChildProcess actor0(node(ACTOR_NODE, ns, "actor0", ddpg_actor(0)), "ddpg_death_actor0");
  ChildProcess actor1(node(ACTOR_NODE, ns, "actor1", ddpg_actor(1)), "ddpg_death_actor1");
  // Both stream, the learner updates; then actor 1 dies.
  ASSERT_TRUE(m.wait(60, [&] {
    std::set<uint32_t> actors;
    for (const Monitor::Chunk& c : m.rollouts) actors.insert(c.actor);
    return actors.size() == 2 && !m.stats.empty() && m.stats.back().msg.updates > 500;
  })) << "two actors never streamed to an updating learner";
  actor1.kill();
  actor1.wait(5);
  // The run completes from actor 0 alone; every report keeps the ratio.
  ASSERT_TRUE(m.wait(120, [&] {
    return !m.stats.empty() && m.stats.back().msg.env_steps >= 12000;
  })) << "the run did not complete after an actor died";
  std::lock_guard<std::mutex> lock(m.mutex);
  const TrainStats& last = m.stats.back().msg;
  EXPECT_NEAR(static_cast<double>(last.updates) / (static_cast<double>(last.env_steps) - 1000), 1.0,
              0.05);
  EXPECT_EQ(last.actors, 1u) << "the dead actor was noticed";
  expect_unspliced_streams(m.rollouts);
}

// Off-policy resume: a learner killed mid-run (SIGKILL) and started again with ~resume continues
// from its last checkpoint (networks, optimizers, the replay buffer, the counts), the actors
// follow the new learner epoch, and the run completes at the update ratio.
TEST(Faults, AKilledOffPolicyLearnerResumesWithItsBuffer) {
  const std::string ns = "/ddpg_resume";
  const std::string dir = ::testing::TempDir() + "/ddpg_resume_checkpoint";
  std::filesystem::remove_all(dir);
  Monitor m(ns);
  std::map<std::string, std::string> params = {
      {"algorithm", "ddpg"},
      {"env", "InvertedPendulum-v2"},
      {"config", source("test/fixtures/ddpg_pendulum.yaml")},
      {"total_steps", "16000"},
      {"checkpoint_dir", dir},
      {"checkpoint_every", "5"},
      {"actor_timeout", "1.0"},
      {"resume", "false"}};
  auto actor_p = actor_params(0, "InvertedPendulum-v2");
  actor_p["envs"] = "1";
  actor_p["mode"] = "off_policy";
  ChildProcess actor(node(ACTOR_NODE, ns, "actor0", actor_p), "ddpg_resume_actor0");
  auto learner = std::make_unique<ChildProcess>(node(LEARNER_NODE, ns, "learner", params),
                                                "ddpg_resume_learner");
  // Past the warm-up and a few checkpoints, then kill it.
  ASSERT_TRUE(m.wait(60, [&] { return !m.stats.empty() && m.stats.back().msg.env_steps > 6000; }));
  learner->kill();
  learner->wait(5);
  const algorithms::Checkpoint saved = algorithms::read_checkpoint(dir);
  const uint64_t saved_steps = saved.state.at("env_steps").get<uint64_t>();
  const int64_t saved_updates = saved.state.at("updates").get<int64_t>();
  EXPECT_GT(saved_steps, 1000u);
  params["resume"] = "true";
  learner = std::make_unique<ChildProcess>(node(LEARNER_NODE, ns, "learner", params),
                                           "ddpg_resume_learner2");
  // Done: the final report is in and the final checkpoint written.
  auto final_checkpoint_steps = [&]() -> uint64_t {
    try {
      return algorithms::read_checkpoint(dir).state.at("env_steps").get<uint64_t>();
    } catch (const std::exception&) {
      return 0;  // being replaced right now
    }
  };
  ASSERT_TRUE(m.wait(120, [&] {
    return !m.stats.empty() && m.stats.back().msg.env_steps >= 16000 &&
           final_checkpoint_steps() == m.stats.back().msg.env_steps;
  })) << "the resumed run did not complete";
  std::lock_guard<std::mutex> lock(m.mutex);
  // The resumed learner's first report continues the saved counts, not zero.
  const Monitor::Stat* first_after = nullptr;
  for (const Monitor::Stat& st : m.stats) {
    if (st.msg.env_steps > saved_steps && st.msg.updates >= static_cast<uint64_t>(saved_updates) &&
        st.msg.replay_size >= saved_steps) {
      first_after = &st;
      break;
    }
  }
  ASSERT_NE(first_after, nullptr) << "no report continued from the checkpoint";
  const TrainStats& last = m.stats.back().msg;
  EXPECT_NEAR(static_cast<double>(last.updates) / (static_cast<double>(last.env_steps) - 1000), 1.0,
              0.05);
  EXPECT_EQ(last.replay_size, last.env_steps) << "the buffer came back whole";
}

// The same for DQN: the resumed learner also gets its priorities back (priorities.bin), so every
// stored transition keeps the priority its updates gave it.
TEST(Faults, AKilledDqnLearnerResumesWithItsBufferAndPriorities) {
  const std::string ns = "/dqn_resume";
  const std::string dir = ::testing::TempDir() + "/dqn_resume_checkpoint";
  std::filesystem::remove_all(dir);
  Monitor m(ns);
  std::map<std::string, std::string> params = {
      {"algorithm", "dqn"},
      {"env", "MinAtar/Breakout-v1"},
      {"config", source("test/fixtures/dqn_breakout.yaml")},
      {"total_steps", "9000"},
      {"checkpoint_dir", dir},
      {"checkpoint_every", "5"},
      {"actor_timeout", "1.0"},
      {"resume", "false"}};
  auto actor_p = actor_params(0, "MinAtar/Breakout-v1");
  actor_p["envs"] = "1";
  actor_p["mode"] = "off_policy";
  ChildProcess actor(node(ACTOR_NODE, ns, "actor0", actor_p), "dqn_resume_actor0");
  auto learner = std::make_unique<ChildProcess>(node(LEARNER_NODE, ns, "learner", params),
                                                "dqn_resume_learner");
  ASSERT_TRUE(m.wait(60, [&] { return !m.stats.empty() && m.stats.back().msg.env_steps > 4000; }));
  learner->kill();
  learner->wait(5);
  const algorithms::Checkpoint saved = algorithms::read_checkpoint(dir);
  const uint64_t saved_steps = saved.state.at("env_steps").get<uint64_t>();
  const algorithms::PrioritizedSampler saved_p = algorithms::PrioritizedSampler::deserialize(
      read_file(dir + "/priorities.bin"), 20000, "priorities.bin");
  EXPECT_GT(saved_steps, 1000u);
  params["resume"] = "true";
  learner = std::make_unique<ChildProcess>(node(LEARNER_NODE, ns, "learner", params),
                                           "dqn_resume_learner2");
  auto final_checkpoint_steps = [&]() -> uint64_t {
    try {
      return algorithms::read_checkpoint(dir).state.at("env_steps").get<uint64_t>();
    } catch (const std::exception&) {
      return 0;
    }
  };
  ASSERT_TRUE(m.wait(120, [&] {
    return !m.stats.empty() && m.stats.back().msg.env_steps >= 9000 &&
           final_checkpoint_steps() == m.stats.back().msg.env_steps;
  })) << "the resumed run did not complete";
  std::lock_guard<std::mutex> lock(m.mutex);
  const TrainStats& last = m.stats.back().msg;
  EXPECT_NEAR(static_cast<double>(last.updates) / (static_cast<double>(last.env_steps) - 1000), 1.0,
              0.05);
  EXPECT_EQ(last.replay_size, last.env_steps) << "the buffer came back whole";
  // Every stored transition has a priority: the saved slots' came back with the buffer (a fresh
  // sampler would hold none for them and never sample them), and the run updated most of them.
  const algorithms::PrioritizedSampler end = algorithms::PrioritizedSampler::deserialize(
      read_file(dir + "/priorities.bin"), 20000, "priorities.bin");
  int set = 0, saved_set = 0, updated = 0;
  for (int i = 0; i < 20000; ++i) {
    set += end.priority(i) > 0;
    saved_set += saved_p.priority(i) > 0;
    updated += end.priority(i) > 0 && end.priority(i) != end.max_priority();
  }
  EXPECT_EQ(saved_set, static_cast<int>(saved_steps));
  EXPECT_EQ(set, static_cast<int>(last.env_steps));
  EXPECT_GT(updated, static_cast<int>(last.env_steps) / 2);
  EXPECT_GE(end.max_priority(), saved_p.max_priority()) << "the largest priority carried on";
}

// A bad off-policy config is refused before any work, naming the key; so is an algorithm that
// does not match the config.
TEST(Faults, BadDdpgConfigsAreRefusedNamingTheKey) {
  const std::string dir = ::testing::TempDir();
  const struct {
    std::string yaml, algorithm, message;
  } cases[] = {
      {"tau: 2\n", "ddpg", "tau: expected a number in (0.000000, 1.000000], got \"2\""},
      {"regularizer: sgld\nrobust_eps: 0.1\nstate_std: [1, 1, 1, 1]\n", "ddpg",
       "regularizer: algorithm ddpg trains without one; use sa_ddpg"},
      {"regularizer: convex\nrobust_eps: 0.1\nstate_std: [1, 1]\n", "sa_ddpg",
       "state_std: 2 values for 4 observation dimensions"},
      {"replay_capacity: 0\n", "ddpg", "replay_capacity: expected an integer in [1, 67108864]"},
      {"batch: 64\n", "ddpg", "batch: unknown key (allowed: hidden, "},
  };
  int k = 0;
  for (const auto& c : cases) {
    const std::string path = dir + "/bad_ddpg_" + std::to_string(k) + ".yaml";
    std::ofstream(path) << c.yaml;
    ChildProcess l(
        node(LEARNER_NODE, "/bad_ddpg", "learner" + std::to_string(k),
             {{"algorithm", c.algorithm}, {"env", "InvertedPendulum-v2"}, {"config", path}}),
        "bad_ddpg_" + std::to_string(k));
    EXPECT_EQ(l.wait(30), 2) << c.yaml;
    const std::string log = l.output();
    EXPECT_NE(log.find(c.message), std::string::npos) << c.yaml << " -> " << log;
    ++k;
  }
}

// The optimal attack's adversary network is checked at start: a missing file, and a network that
// does not map a state to one value per dimension, stop the adversary naming the parameter.
TEST(Faults, BadAdversaryPoliciesAreRefusedNamingTheParameter) {
  const std::string pendulum_policy =
      std::string(SA_RL_SOURCE_DIR) + "/test/fixtures/ppo_pendulum/policy.json";  // 4 -> 1
  const struct {
    std::string path, message;
  } cases[] = {
      {"/nonexistent/adversary.json", "~adversary_policy: "},
      {pendulum_policy, "maps 4 to 1 values; a perturbation has one per observation dimension"},
  };
  int k = 0;
  for (const auto& c : cases) {
    ChildProcess a(node(ADVERSARY_NODE, "/bad_adversary", "adversary" + std::to_string(k),
                        {{"adversary_policy", c.path}}),
                   "bad_adversary_" + std::to_string(k));
    EXPECT_EQ(a.wait(30), 2) << c.path;
    const std::string log = a.output();
    EXPECT_NE(log.find(c.message), std::string::npos) << c.path << " -> " << log;
    ++k;
  }
}

// Adversary training's victim is checked at start by the learner and by the actors: a missing
// checkpoint, a victim of another task, a Q-policy (DQN) victim, a budget <= 0 and an
// agent with a regularizer stop the node naming the parameter.
TEST(Faults, BadVictimsAreRefusedNamingTheParameter) {
  const std::string fixtures = std::string(SA_RL_SOURCE_DIR) + "/test/fixtures/";
  const struct {
    std::string env, victim, eps, config, message;
  } cases[] = {
      {"InvertedPendulum-v2", "/nonexistent", "0.1", "", "/nonexistent: not a directory"},
      {"Hopper-v3", fixtures + "ppo_pendulum", "0.1", "", "was trained on InvertedPendulum-v2"},
      // A DQN victim is one of its own game only (PA-AD's Atari director trains against it).
      {"InvertedPendulum-v2", fixtures + "dqn_breakout_checkpoint", "0.1", "",
       "was trained on MinAtar/Breakout-v1"},
      {"InvertedPendulum-v2", fixtures + "ppo_pendulum", "0.0", "", "victim eps: expected"},
      {"InvertedPendulum-v2", fixtures + "ppo_pendulum", "0.1",
       fixtures + "sa_ppo_sgld_pendulum.yaml", "~victim: the adversary trains with algorithm ppo"},
  };
  int k = 0;
  for (const auto& c : cases) {
    std::map<std::string, std::string> params = {
        {"env", c.env}, {"victim", c.victim}, {"victim_eps", c.eps}};
    if (!c.config.empty()) params["config"] = c.config;
    for (const bool learner : {true, false}) {
      if (!learner && !c.config.empty()) continue;  // the actor has no config
      const std::string name = (learner ? "learner" : "actor") + std::to_string(k);
      ChildProcess p(node(learner ? LEARNER_NODE : ACTOR_NODE, "/bad_victim", name, params),
                     "bad_victim_" + name);
      EXPECT_EQ(p.wait(30), 2) << name << " " << c.victim;
      const std::string log = p.output();
      EXPECT_NE(log.find(c.message), std::string::npos) << name << " -> " << log;
    }
    ++k;
  }
}

// Bad choices a launch file passes through are refused at start naming what exists: an unknown
// algorithm, a task without a config of the algorithm's, an unknown attack (learner, actor,
// evaluator).
TEST(Faults, UnknownAlgorithmsConfigsAndAttacksAreRefusedNamingWhatExists) {
  const std::string ckpt = source("test/fixtures/ppo_pendulum");
  const struct {
    const char* executable;
    std::map<std::string, std::string> params;
    std::string message;
  } cases[] = {
      {LEARNER_NODE, {{"algorithm", "foo"}},
       "~algorithm: unknown algorithm 'foo' (expected " + algorithms::algorithm_names() + ")"},
      {LEARNER_NODE,
       {{"algorithm", "dqn"},
        {"env", "MinAtar/Freeway-v0"},
        {"config", source("config/dqn/MinAtar_Freeway-v0.yaml")}},
       "MinAtar_Freeway-v0.yaml: no such file; the configs in " + source("config/dqn") +
           " are for MinAtar_Asterix-v1, MinAtar_Breakout-v1, MinAtar_Freeway-v1"},
      {LEARNER_NODE, {{"training_attack", "fgsm"}},
       "~training_attack: unknown attack 'fgsm' (attacks: none, random, critic, mad, rs, rs_mad, "
       "pgd, optimal, paad)"},
      {ACTOR_NODE, {{"attack", "fgsm"}}, "~attack: unknown attack 'fgsm' (attacks: none, random"},
      {EVALUATOR_NODE,
       {{"attack", "fgsm"}, {"checkpoint", ckpt}, {"out", ::testing::TempDir() + "/eval_fgsm"}},
       "~attack: unknown attack 'fgsm' (attacks: none, random"},
  };
  int k = 0;
  for (const auto& c : cases) {
    const std::string name = "node" + std::to_string(k++);
    ChildProcess p(node(c.executable, "/bad_choice", name, c.params), "bad_choice_" + name);
    EXPECT_EQ(p.wait(30), 2) << name;
    const std::string log = p.output();
    EXPECT_NE(log.find(c.message), std::string::npos) << name << " -> " << log;
  }
}

// ATLA's settings are checked at start: a config that is not ATLA's, a regularizer that does not
// fit the algorithm, an adversary with a regularizer, a victim or a training attack besides.
TEST(Faults, BadAtlaSettingsAreRefusedNamingTheParameter) {
  const std::string dir = ::testing::TempDir();
  const std::string atla = source("config/atla_ppo/InvertedPendulum-v2.yaml");
  const std::string bad_adversary = dir + "/atla_bad_adversary.yaml";
  std::ofstream(bad_adversary) << "agent: {}\nadversary: {regularizer: sgld}\n";
  const struct {
    std::map<std::string, std::string> params;
    std::string message;
  } cases[] = {
      {{{"algorithm", "atla_ppo"}, {"config", source("config/ppo/InvertedPendulum-v2.yaml")}},
       "steps_per_iteration: unknown key"},
      {{{"algorithm", "atla_sa_ppo"}, {"config", atla}},
       "agent.regularizer: algorithm atla_sa_ppo needs sgld or convex"},
      {{{"algorithm", "atla_ppo"},
        {"config", source("config/atla_sa_ppo_sgld/InvertedPendulum-v2.yaml")}},
       "agent.regularizer: algorithm atla_ppo trains without one; use atla_sa_ppo"},
      {{{"algorithm", "atla_ppo"}, {"config", bad_adversary}}, "adversary.regularizer"},
      {{{"algorithm", "atla_ppo"},
        {"config", atla},
        {"victim", source("test/fixtures/ppo_pendulum")},
        {"victim_eps", "0.1"}},
       "ATLA trains its own adversary"},
      {{{"algorithm", "atla_ppo"}, {"config", atla}, {"training_attack", "critic"}},
       "ATLA trains its own adversary"},
      {{{"algorithm", "atla"}}, "~algorithm: unknown algorithm 'atla' (expected ppo, sa_ppo, atla_ppo, atla_sa_ppo"},
  };
  int k = 0;
  for (const auto& c : cases) {
    std::map<std::string, std::string> params = c.params;
    params["env"] = "InvertedPendulum-v2";
    const std::string name = "learner" + std::to_string(k++);
    ChildProcess p(node(LEARNER_NODE, "/bad_atla", name, params), "bad_atla_" + name);
    EXPECT_EQ(p.wait(30), 2) << name;
    const std::string log = p.output();
    EXPECT_NE(log.find(c.message), std::string::npos) << name << " -> " << log;
  }
}

// ATLA killed mid-run (SIGKILL) and resumed: both policies come back (the adversary from
// adversary/), the alternation goes on where it was, steps stay exact, and the final checkpoint
// counts every round of both.
TEST(Faults, AKilledAtlaLearnerResumesBothPolicies) {
  const std::string ns = "/atla_resume";
  const fs::path dir = fs::temp_directory_path() / ("sa_rl_atla_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  Monitor m(ns);
  auto params = learner_params(5, kSteps);  // 5 rounds: 10 iterations
  params["algorithm"] = "atla_ppo";
  params["config"] = source("config/atla_ppo/Hopper-v3.yaml");
  params["checkpoint_dir"] = dir.string();
  auto learner =
      std::make_unique<ChildProcess>(node(LEARNER_NODE, ns, "learner", params), "atla_learner");
  ChildProcess actor(node(ACTOR_NODE, ns, "actor0", actor_params(0)), "atla_actor0");
  ASSERT_TRUE(m.wait(90, [&] { return m.last_iteration() >= 3; }));
  learner->kill();
  learner->wait(5);
  uint64_t reached = 0;
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    reached = m.last_iteration();
  }
  const nlohmann::json before = nlohmann::json::parse(read_file((dir / "state.json").string()));
  params["resume"] = "true";
  const auto restarted_at = Clock::now();
  learner =
      std::make_unique<ChildProcess>(node(LEARNER_NODE, ns, "learner", params), "atla_learner2");
  ASSERT_TRUE(m.wait(120, [&] { return m.last_iteration() >= 10; })) << "did not finish";
  for (int i = 0;
       i < 100 && nlohmann::json::parse(read_file((dir / "state.json").string()))["iteration"] < 10;
       ++i)
    ros::WallDuration(0.1).sleep();
  std::lock_guard<std::mutex> lock(m.mutex);
  uint64_t first_after = 0;
  for (const auto& s : m.stats) {
    // Odd iterations (1, 3, ...) train the agent, even ones its adversary.
    EXPECT_EQ(s.msg.atla_role, s.msg.iteration % 2 == 1 ? "agent" : "adversary")
        << "iteration " << s.msg.iteration;
    if (first_after == 0 && s.at > restarted_at) first_after = s.msg.iteration;
  }
  EXPECT_GE(first_after, reached) << "more than one iteration lost";
  EXPECT_LE(first_after, reached + 1);
  expect_exact_steps(m.stats, kSteps);
  const nlohmann::json state = nlohmann::json::parse(read_file((dir / "state.json").string()));
  EXPECT_EQ(state["algorithm"], "atla_ppo");
  EXPECT_EQ(state["atla"]["agent_iterations_done"], 5);
  EXPECT_EQ(state["atla"]["adversary_iterations_done"], 5);
  EXPECT_GE(before["atla"]["adversary_iterations_done"].get<int>(), 1);
  // The adversary is a checkpoint of its own, resumed: its optimizer kept counting.
  const algorithms::Checkpoint adversary =
      algorithms::read_checkpoint((dir / "adversary").string());
  EXPECT_EQ(adversary.policy.policy.network.input_size(), 11);
  EXPECT_EQ(adversary.policy.policy.network.output_size(), 11);
  EXPECT_TRUE(adversary.policy.policy.observation_filter.has_value());
  EXPECT_EQ(adversary.state["iteration"], 5);
  EXPECT_EQ(adversary.optimizer["policy"]["steps"].get<long>(), 5L * 10 * 32)
      << "10 epochs x 32 minibatches per adversary iteration, all 5 counted";
  std::printf("ATLA: killed after iteration %lu; resumed with iteration %lu\n",
              static_cast<unsigned long>(reached), static_cast<unsigned long>(first_after));
}

// The same for the DQN family, and for an algorithm that does not fit the task's actions.
TEST(Faults, BadDqnConfigsAreRefusedNamingTheKey) {
  const std::string dir = ::testing::TempDir();
  const struct {
    std::string yaml, algorithm, env, message;
  } cases[] = {
      {"per_alpha: -1\n", "dqn", "MinAtar/Breakout-v1",
       "per_alpha: expected a number in [0.000000, 10.000000], got \"-1\""},
      {"regularizer: convex\nrobust_eps: 0.1\n", "dqn", "MinAtar/Breakout-v1",
       "regularizer: algorithm dqn trains without one; use sa_dqn"},
      {"robust_eps: 0.1\n", "sa_dqn", "MinAtar/Freeway-v1",
       "regularizer: algorithm sa_dqn needs convex or pgd"},
      {"lr: 1.0e-4\n", "dqn", "InvertedPendulum-v2",
       "algorithm: dqn needs a task with discrete actions"},
      {"hidden: [64, 64]\n", "ddpg", "MinAtar/Breakout-v1",
       "algorithm: ddpg needs a task with continuous actions"},
  };
  int k = 0;
  for (const auto& c : cases) {
    const std::string path = dir + "/bad_dqn_" + std::to_string(k) + ".yaml";
    std::ofstream(path) << c.yaml;
    ChildProcess l(node(LEARNER_NODE, "/bad_dqn", "learner" + std::to_string(k),
                        {{"algorithm", c.algorithm}, {"env", c.env}, {"config", path}}),
                   "bad_dqn_" + std::to_string(k));
    EXPECT_EQ(l.wait(30), 2) << c.yaml;
    const std::string log = l.output();
    EXPECT_NE(log.find(c.message), std::string::npos) << c.yaml << " -> " << log;
    ++k;
  }
}

// A peer of the graph with its key gone wrong (a bug, or a stolen key): well signed, malformed.
// The peer without the key is the next test's.
TEST(Faults, HostileMessagesAreCountedAndTheGraphKeepsTraining) {
  const std::string ns = "/hostile";
  Monitor m(ns);
  auto params = pendulum_learner_params(400);
  ChildProcess learner(node(LEARNER_NODE, ns, "learner", params), "hostile_learner");
  ChildProcess actor0(node(ACTOR_NODE, ns, "actor0", actor_params(0, "InvertedPendulum-v2")),
                      "hostile_actor0");
  ChildProcess actor1(node(ACTOR_NODE, ns, "actor1", actor_params(1, "InvertedPendulum-v2")),
                      "hostile_actor1");
  ChildProcess adversary(node(ADVERSARY_NODE, ns, "adversary", {}), "hostile_adversary");
  ChildProcess certifier(node(CERTIFIER_NODE, ns, "certifier", {}), "hostile_certifier");
  ASSERT_TRUE(m.wait(60, [&] { return m.last_iteration() >= 2 && m.last_rollout; }));
  ros::NodeHandle nh(ns);
  ros::Publisher rollouts = nh.advertise<Rollout>("rollouts", 1000);
  ros::Publisher policies = nh.advertise<PolicyParams>("policy", 100);
  ros::Publisher statuses = nh.advertise<ActorStatus>("actor_status", 100);
  // Every receiver connected before the first hostile message: rollouts to the learner, the
  // certifier and this Monitor; policies to both actors, the adversary, the certifier and the
  // Monitor (counting the Monitor, >= 2 rollout subscribers once let the batch go out before the
  // certifier was there, and it counted none); statuses to the learner (unwaited, a CI once
  // sent all 20 before it had connected).
  ASSERT_TRUE(m.wait(30, [&] {
    return rollouts.getNumSubscribers() >= 3 && policies.getNumSubscribers() >= 5 &&
           statuses.getNumSubscribers() >= 1;
  }));
  Rollout real;
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    real = *m.last_rollout;
  }
  ActorStatus hostile_status;
  hostile_status.actor_id = 77;
  hostile_status.actor_epoch = 5;
  hostile_status.envs = 0;
  int sent = 0;
  for (int round = 0; round < 20; ++round) {
    Rollout r = real;  // a duplicate of a chunk the learner already took (or refused)
    rollouts.publish(test::signed_msg(r, rollouts.getTopic()));
    r.rewards.pop_back();  // wrong size
    rollouts.publish(test::signed_msg(r, rollouts.getTopic()));
    r = real;
    r.observations[0] = std::nanf("");
    r.sequence += 1000000;
    rollouts.publish(test::signed_msg(r, rollouts.getTopic()));
    r = real;
    r.steps = 0xffffffffu;  // sizes whose product wraps
    r.envs = 0x10000001u;
    r.sequence += 2000000 + round;
    rollouts.publish(test::signed_msg(r, rollouts.getTopic()));
    r = real;
    r.learner_epoch ^= 0x5a5a;
    r.sequence += 3000000 + round;
    rollouts.publish(test::signed_msg(r, rollouts.getTopic()));
    PolicyParams p;
    p.policy.architecture = "{\"layers\": [{\"type\": \"dense\", \"in\": 99999999999}]}";
    policies.publish(test::signed_msg(p, policies.getTopic()));
    p.policy.architecture = "not json";
    p.log_std = {std::nanf("")};
    policies.publish(test::signed_msg(p, policies.getTopic()));
    statuses.publish(test::signed_msg(hostile_status, statuses.getTopic()));
    sent += 8;
    ros::WallDuration(0.02).sleep();  // let the small subscriber queues (certifier: 10) drain
  }
  // Hostile requests to the services.
  Perturb perturb;
  perturb.request.attack = "random";
  perturb.request.eps = 0.1;
  perturb.request.batch = 0x40000000u;
  perturb.request.observation_size = 16;
  perturb.request.observations = {1, 2, 3};
  ASSERT_TRUE(test::signed_call(ns + "/perturb", perturb));
  EXPECT_FALSE(perturb.response.ok);
  perturb.request.batch = 1;
  perturb.request.observation_size = 3;
  perturb.request.eps = std::nan("");
  ASSERT_TRUE(test::signed_call(ns + "/perturb", perturb));
  EXPECT_FALSE(perturb.response.ok);
  Certify certify;
  certify.request.batch = 2;
  certify.request.observation_size = 4;  // the policy has 4 inputs; values missing
  certify.request.observations = {1, 2};
  ASSERT_TRUE(test::signed_call(ns + "/certify", certify));
  EXPECT_FALSE(certify.response.ok);
  certify.request.method = "no-such-method";
  ASSERT_TRUE(test::signed_call(ns + "/certify", certify));
  EXPECT_FALSE(certify.response.ok);
  // Still training: more iterations after the batch, all exact.
  const uint64_t after = m.last_iteration();
  EXPECT_TRUE(m.wait(60, [&] { return m.last_iteration() >= after + 5; })) << "training stopped";
  EXPECT_TRUE(learner.running() && actor0.running() && actor1.running() && adversary.running() &&
              certifier.running());
  auto count = [&](const std::string& node, const std::string& key) { return m.count(node, key); };
  // Sent: 20 duplicates, 60 malformed, 20 of another learner epoch. A topic may drop a message
  // (a new connection's first, a full queue), so at least half of each must have been counted.
  // The counts come on /diagnostics (1 Hz) once each node has worked through its queue. The
  // certifier keeps the newest 10 rollouts of its queue: when it is slow (a loaded machine) the
  // actors' chunks crowd the whole batch out (a CI beside two trainings counted 0, twice), so
  // a malformed chunk (and a hostile status) goes on being sent, 10 a second, until it has
  // counted one.
  auto all_counted = [&] {
    return count("learner", "rejected.duplicate_rollout") >= 10 &&
           count("learner", "rejected.rollout") >= 30 &&
           count("learner", "rejected.stale_epoch") >= 10 &&
           count("learner", "rejected.actor_status.envs") >= 1 &&
           count("actor0", "rejected.policy") >= 1 &&
           count("adversary", "rejected.request.size") >= 1 &&
           count("certifier", "rejected.rollout") >= 1;
  };
  const ros::WallTime counted_by = ros::WallTime::now() + ros::WallDuration(60);
  for (;;) {
    {
      std::lock_guard<std::mutex> lock(m.mutex);
      if (all_counted()) break;
    }
    if (ros::WallTime::now() > counted_by) break;
    Rollout r = real;
    r.rewards.pop_back();
    rollouts.publish(test::signed_msg(r, rollouts.getTopic()));
    statuses.publish(test::signed_msg(hostile_status, statuses.getTopic()));
    ros::WallDuration(0.1).sleep();
  }
  std::lock_guard<std::mutex> lock(m.mutex);
  expect_exact_steps(m.stats, 1024);
  EXPECT_GE(count("learner", "rejected.duplicate_rollout"), 10);
  EXPECT_GE(count("learner", "rejected.rollout"), 30);
  EXPECT_GE(count("learner", "rejected.stale_epoch"), 10);
  EXPECT_GE(count("learner", "rejected.actor_status.envs"), 1);
  EXPECT_GE(count("actor0", "rejected.policy"), 1);
  EXPECT_GE(count("adversary", "rejected.request.size"), 1);
  EXPECT_GE(count("certifier", "rejected.rollout"), 1);
  std::printf(
      "%d hostile messages and 4 hostile requests sent; training went on to iteration %lu\n", sent,
      static_cast<unsigned long>(m.last_iteration()));
}

// A peer without the graph's key (ros/auth.h): a forged "failed" status and forged rollouts under
// a live actor's id and epoch with sequence numbers ahead of it, genuine chunks and statuses
// replayed as they were sent, forged policies, and calls to every service (signed with another
// key, or not at all). Each is refused and counted before it is used; the training goes on with
// exact step counts, and the services do nothing.
TEST(Faults, APeerWithoutTheKeyIsRefusedAndTheGraphKeepsTraining) {
  const std::string ns = "/keyless";
  const fs::path dir = fs::temp_directory_path() / ("sa_rl_keyless_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  Monitor m(ns);
  // The actor's genuine statuses, to replay and to forge from.
  std::mutex status_mutex;
  ActorStatus::ConstPtr genuine_status;
  ros::Subscriber status_sub = ros::NodeHandle(ns).subscribe<ActorStatus>(
      "actor_status", 100, [&](const ActorStatus::ConstPtr& s) {
        std::lock_guard<std::mutex> lock(status_mutex);
        if (s->actor_id == 0) genuine_status = s;
      });
  auto params = pendulum_learner_params(400);
  params["checkpoint_dir"] = dir.string();
  ChildProcess learner(node(LEARNER_NODE, ns, "learner", params), "keyless_learner");
  ChildProcess actor0(node(ACTOR_NODE, ns, "actor0", actor_params(0, "InvertedPendulum-v2")),
                      "keyless_actor0");
  ChildProcess adversary(node(ADVERSARY_NODE, ns, "adversary", {}), "keyless_adversary");
  ChildProcess certifier(node(CERTIFIER_NODE, ns, "certifier", {}), "keyless_certifier");
  ASSERT_TRUE(m.wait(60, [&] {
    std::lock_guard<std::mutex> lock(status_mutex);
    return m.last_iteration() >= 2 && m.last_rollout && genuine_status;
  })) << learner.log();
  ros::NodeHandle nh(ns);
  ros::Publisher rollouts = nh.advertise<Rollout>("rollouts", 1000);
  ros::Publisher policies = nh.advertise<PolicyParams>("policy", 100);
  ros::Publisher statuses = nh.advertise<ActorStatus>("actor_status", 100);
  ASSERT_TRUE(m.wait(30, [&] {
    return rollouts.getNumSubscribers() >= 3 && policies.getNumSubscribers() >= 4 &&
           statuses.getNumSubscribers() >= 2;
  }));
  auth::Digest other{};
  other[0] = 0x5a;  // not the graph's key
  const GraphAuth forger(auth::Key::from_bytes(other), "/actor0");
  Rollout real;
  ActorStatus status;
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    real = *m.last_rollout;
  }
  {
    std::lock_guard<std::mutex> lock(status_mutex);
    status = *genuine_status;
  }
  // The replays first, while the genuine messages are the newest of their sender.
  for (int round = 0; round < 20; ++round) {
    rollouts.publish(real);
    statuses.publish(status);
    ros::WallDuration(0.01).sleep();
  }
  int forged = 0;
  for (int round = 0; round < 20; ++round) {
    ActorStatus failed = status;  // the live actor's id and epoch: would stop the training
    failed.state = "failed";
    failed.error = "forged";
    failed.auth.counter += 1000 + round;  // ahead of the actor's own, the old tag
    statuses.publish(failed);
    forger.sign(failed, statuses.getTopic());
    statuses.publish(failed);
    Rollout ahead = real;  // the live stream, sequence numbers ahead of it
    ahead.sequence += 1 + round;
    rollouts.publish(ahead);
    forger.sign(ahead, rollouts.getTopic());
    rollouts.publish(ahead);
    ahead.auth = Auth();  // unsigned
    rollouts.publish(ahead);
    PolicyParams policy;  // a forged policy for the actor, the adversary and the certifier
    policy.version = 1000000 + round;
    policy.policy.architecture = "{}";
    forger.sign(policy, policies.getTopic());
    policies.publish(policy);
    forged += 6;
    ros::WallDuration(0.02).sleep();
  }
  // The services, from a caller without the key: refused, nothing done.
  SaveCheckpoint save;
  save.request.path = (dir / "forged_save").string();
  forger.sign_request(save.request, ros::names::resolve(ns + "/save_checkpoint"));
  ASSERT_TRUE(ros::service::call(ns + "/save_checkpoint", save));
  EXPECT_FALSE(save.response.ok);
  EXPECT_NE(save.response.error.find("not signed with the graph's key"), std::string::npos)
      << save.response.error;
  LoadCheckpoint load;
  load.request.path = dir.string();
  ASSERT_TRUE(ros::service::call(ns + "/load_checkpoint", load));  // unsigned
  EXPECT_FALSE(load.response.ok);
  Perturb perturb;
  perturb.request.attack = "none";
  perturb.request.batch = 1;
  perturb.request.observation_size = 4;
  perturb.request.observations = {0, 0, 0, 0};
  forger.sign_request(perturb.request, ros::names::resolve(ns + "/perturb"));
  ASSERT_TRUE(ros::service::call(ns + "/perturb", perturb));
  EXPECT_FALSE(perturb.response.ok);
  EXPECT_TRUE(perturb.response.observations.empty());
  Certify certify;
  certify.request.batch = 1;
  certify.request.observation_size = 4;
  certify.request.observations = {0, 0, 0, 0};
  ASSERT_TRUE(ros::service::call(ns + "/certify", certify));
  EXPECT_FALSE(certify.response.ok);
  // The same perturb call, signed: answered (the refusals above are the key's doing).
  perturb.response = Perturb::Response();
  ASSERT_TRUE(test::signed_call(ns + "/perturb", perturb));
  EXPECT_TRUE(perturb.response.ok) << perturb.response.error;

  const uint64_t after = m.last_iteration();
  EXPECT_TRUE(m.wait(60, [&] { return m.last_iteration() >= after + 5; })) << "training stopped";
  EXPECT_TRUE(learner.running() && actor0.running() && adversary.running() && certifier.running());
  auto count = [&](const std::string& node, const std::string& key) { return m.count(node, key); };
  auto all_counted = [&] {
    return count("learner", "rejected.auth.rollouts.replayed") >= 10 &&
           count("learner", "rejected.auth.actor_status.replayed") >= 10 &&
           count("learner", "rejected.auth.actor_status.bad_tag") >= 20 &&
           count("learner", "rejected.auth.rollouts.bad_tag") >= 20 &&
           count("learner", "rejected.auth.rollouts.unsigned") >= 10 &&
           count("learner", "rejected.auth.save_checkpoint.request.bad_tag") == 1 &&
           count("learner", "rejected.auth.load_checkpoint.request.unsigned") == 1 &&
           count("actor0", "rejected.auth.policy.bad_tag") >= 10 &&
           count("adversary", "rejected.auth.policy.bad_tag") >= 10 &&
           count("adversary", "rejected.auth.perturb.request.bad_tag") == 1 &&
           count("certifier", "rejected.auth.certify.request.unsigned") == 1;
  };
  EXPECT_TRUE(m.wait(30, all_counted));
  std::lock_guard<std::mutex> lock(m.mutex);
  // Nothing forged was taken: every iteration exact, no stop, no chunk acted with a forged policy.
  expect_exact_steps(m.stats, 1024);
  for (const Monitor::Chunk& c : m.rollouts) EXPECT_LT(c.version, 1000000u);
  EXPECT_EQ(count("learner", "rejected.rollout"), 0);
  EXPECT_EQ(count("actor0", "rejected.policy"), 0);
  EXPECT_FALSE(fs::exists(dir / "forged_save"));
  for (const char* key :
       {"rejected.auth.rollouts.replayed", "rejected.auth.actor_status.replayed",
        "rejected.auth.actor_status.bad_tag", "rejected.auth.rollouts.bad_tag",
        "rejected.auth.rollouts.unsigned"})
    std::printf("learner %s: %ld\n", key, count("learner", key));
  std::printf("%d forged and 40 replayed messages, 4 unauthenticated calls; training went on to "
              "iteration %lu\n",
              forged, static_cast<unsigned long>(m.last_iteration()));
  // The learner checkpoints into dir every iteration (temp file, rename): stop it before the
  // directory goes, or remove_all races its renames (a file listed, then gone).
  learner.kill(SIGINT);
  EXPECT_GE(learner.wait(30), 0) << "the learner did not stop";
  fs::remove_all(dir);
}

// ~start_after_subscribers holds the actors out until train_stats has that many subscribers, so
// an observer sees every iteration from the first; with none by ~start_timeout the learner stops
// with an error, having admitted no actor.
TEST(Faults, ALearnerWaitsForItsObserverAndStopsAtTheDeadlineWithoutOne) {
  {
    const std::string ns = "/start_gate_alone";
    auto params = pendulum_learner_params(5);
    params["start_after_subscribers"] = "1";
    params["start_timeout"] = "3";
    ChildProcess learner(node(LEARNER_NODE, ns, "learner", params), "start_gate_learner");
    ChildProcess actor(node(ACTOR_NODE, ns, "actor0", actor_params(0, "InvertedPendulum-v2")),
                       "start_gate_actor");
    EXPECT_EQ(learner.wait(60), 3);
    const std::string log = learner.output();
    EXPECT_NE(log.find("not ready to start after 3 s (~start_timeout): "
                       "~start_after_subscribers = 1 (subscribers on /start_gate_alone/train_stats) "
                       "did not happen"),
              std::string::npos)
        << log;
    EXPECT_EQ(log.find("joined"), std::string::npos) << "an actor was admitted: " << log;
  }
  const std::string ns = "/start_gate";
  auto params = pendulum_learner_params(5);
  params["start_after_subscribers"] = "1";
  ChildProcess actor(node(ACTOR_NODE, ns, "actor0", actor_params(0, "InvertedPendulum-v2")),
                     "start_gate_actor");
  ChildProcess learner(node(LEARNER_NODE, ns, "learner", params), "start_gate_learner");
  ros::WallDuration(3.0).sleep();  // time enough to train 5 short iterations, were it not held
  Monitor m(ns);
  ASSERT_TRUE(m.wait(120, [&] { return m.last_iteration() >= 5; }));
  std::lock_guard<std::mutex> lock(m.mutex);
  ASSERT_FALSE(m.stats.empty());
  EXPECT_EQ(m.stats.front().msg.iteration, 1u) << "the observer missed the first iterations";
  expect_exact_steps(m.stats, 1024);
}

}  // namespace
}  // namespace sa_rl::ros_bridge

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_faults");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
