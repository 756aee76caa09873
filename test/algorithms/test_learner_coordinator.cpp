// The learner's coordinators without ROS (learner_coordinator.h): a test host in place of the
// node, test actors in place of the actor nodes. Trained through a coordinator, every on-policy
// algorithm gives the parameters of the same training driven straight through its learner
// (golden_runs.h); grants, stalls, deaths, restarts, refusals, the start gate, step credits and
// checkpoints behave as the node promises.

#include <gtest/gtest.h>

#include <thread>
#include <tuple>

#include <atomic>
#include <condition_variable>
#include <filesystem>
#include <map>
#include <mutex>

#include "golden_actor.h"
#include "sa_rl/algorithms/learner_coordinator.h"
#include "sa_rl/common/atomic_file.h"
#include "sa_rl/common/error.h"
#include "tool_runner.h"

namespace sa_rl::test {
namespace {

using algorithms::ActorReport;
using algorithms::Grant;
using algorithms::LearnerCoordinator;
using algorithms::PolicySnapshot;
using algorithms::RolloutHeader;
using algorithms::StreamId;
using algorithms::TrainingReport;
using Clock = LearnerCoordinator::Clock;
using std::chrono::duration;
using std::chrono::milliseconds;

constexpr uint64_t kEpoch = 5;

// Records what the coordinator asks its host to do.
class TestHost : public algorithms::LearnerHost {
 public:
  void publish_policy(const PolicySnapshot& policy, uint64_t epoch,
                      const std::vector<Grant>& grants) override {
    std::lock_guard<std::mutex> lock(mutex_);
    EXPECT_EQ(epoch, kEpoch);
    policies_.push_back(policy);
    grants_.push_back(grants);
    changed_locked();
  }
  void publish_credits(uint64_t epoch,
                       const std::vector<std::pair<StreamId, int64_t>>& credits) override {
    std::lock_guard<std::mutex> lock(mutex_);
    EXPECT_EQ(epoch, kEpoch);
    credits_.clear();
    for (const auto& [stream, credit] : credits) credits_[stream] = credit;
    ++credit_messages_;
    changed_locked();
  }
  void publish_report(const TrainingReport& report) override {
    std::lock_guard<std::mutex> lock(mutex_);
    reports_.push_back(report);
    changed_locked();
  }
  void reject(const std::string& kind, const std::string& why) override {
    std::lock_guard<std::mutex> lock(mutex_);
    ++rejections_[kind];
    last_rejection_ = why;
    changed_locked();
  }
  void finished() override {
    std::lock_guard<std::mutex> lock(mutex_);
    ++finished_;
    changed_locked();
  }
  void failed(int code, const std::string& why) override {
    std::lock_guard<std::mutex> lock(mutex_);
    failed_code_ = code;
    failed_why_ = why;
    changed_locked();
  }

  PolicySnapshot policy() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return policies_.back();
  }
  size_t policies() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return policies_.size();
  }
  // The latest grants' steps for `stream` (the sum over its grants).
  long granted(const StreamId& stream) const {
    std::lock_guard<std::mutex> lock(mutex_);
    long steps = 0;
    for (const Grant& g : grants_.back())
      if (g.stream == stream) steps += g.steps;
    return steps;
  }
  size_t grants_now() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return grants_.back().size();
  }
  std::map<StreamId, int64_t> credits() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return credits_;
  }
  std::vector<TrainingReport> reports() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return reports_;
  }
  long rejected(const std::string& kind) const {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = rejections_.find(kind);
    return it == rejections_.end() ? 0 : it->second;
  }
  long rejected() const {
    std::lock_guard<std::mutex> lock(mutex_);
    long n = 0;
    for (const auto& [kind, count] : rejections_) n += count;
    return n;
  }
  int finished_count() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return finished_;
  }
  int failed_code() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return failed_code_;
  }
  std::string failed_why() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return failed_why_;
  }
  // Until `done()` holds (checked again whenever the coordinator calls the host) or `seconds`
  // pass. done() reads the host through its locking getters, so it runs unlocked; a call that
  // lands while it runs moves changes_ on and is not missed.
  template <class Predicate>
  bool wait_until(Predicate done, double seconds) {
    const auto deadline = std::chrono::steady_clock::now() + duration<double>(seconds);
    std::unique_lock<std::mutex> lock(mutex_);
    while (true) {
      const uint64_t seen = changes_;
      lock.unlock();
      const bool d = done();
      lock.lock();
      if (d) return true;
      if (!changed_.wait_until(lock, deadline, [&] { return changes_ != seen; })) return false;
    }
  }
  int credit_messages() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return credit_messages_;
  }

 private:
  void changed_locked() {
    ++changes_;
    changed_.notify_all();
  }
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  uint64_t changes_ = 0;  // calls from the coordinator so far
  std::vector<PolicySnapshot> policies_;
  std::vector<std::vector<Grant>> grants_;
  std::map<StreamId, int64_t> credits_;
  int credit_messages_ = 0;
  std::vector<TrainingReport> reports_;
  std::map<std::string, long> rejections_;
  std::string last_rejection_, failed_why_;
  int finished_ = 0, failed_code_ = 0;
};

algorithms::TrainerSetup golden_setup(const std::string& task, const std::string& yaml) {
  algorithms::TrainerSetup s;
  s.env = task;
  s.config = ConfigNode::from_string(yaml, "golden.yaml");
  s.seed = kGoldenSeed;
  s.iterations = kGoldenIterations;
  return s;
}

algorithms::CoordinatorSettings settings_with(const std::string& checkpoint_dir = "") {
  algorithms::CoordinatorSettings s;
  s.learner_epoch = kEpoch;
  s.checkpoint_dir = checkpoint_dir;
  return s;
}

ActorReport status_of(const StreamId& stream, uint32_t envs = 2, uint64_t env_steps = 0) {
  ActorReport r;
  r.stream = stream;
  r.envs = envs;
  r.chunk_steps = 16;
  r.env_steps = env_steps;
  return r;
}

RolloutHeader header_of(const StreamId& stream, uint64_t sequence, const PolicySnapshot& policy,
                        const algorithms::StepChunk& chunk) {
  RolloutHeader h;
  h.stream = stream;
  h.sequence = sequence;
  h.policy_version = policy.version;
  h.learner_epoch = kEpoch;
  h.observation_size = static_cast<uint32_t>(chunk.raw_observations.cols());
  h.action_size = static_cast<uint32_t>(chunk.actions.cols());
  return h;
}

// A chunk of `steps_per_env` steps on 2 copies of the golden task with `policy`.
class PpoTestActor {
 public:
  PpoTestActor() : env_(kGoldenTask, 2, kGoldenSeed, 1), filter_(4, 10.0), collector_(env_, filter_, 10.0) {}
  algorithms::StepChunk chunk(const PolicySnapshot& s, int steps_per_env) {
    return collector_.collect_steps({s.policy.network, s.policy.log_std}, *s.value, steps_per_env,
                                    rng_);
  }

 private:
  envs::VectorEnv env_;
  nn::ObservationFilter filter_;
  algorithms::RolloutCollector collector_;
  Rng rng_{3};
};

// ---- on-policy ----------------------------------------------------------------------------

// The golden runs of the on-policy algorithms through a coordinator, one actor (stream 1, epoch
// 77) taking each published version's grant: the learner path's parameters bit for bit, one
// report per update, the last checkpoint with the whole curve, a final version without grants.
TEST(LearnerCoordinator, OnPolicyTrainingGivesTheLearnerPathsParameters) {
  const ScratchDir scratch("coordinator_golden");
  struct Run {
    std::string algorithm, yaml;
    uint64_t direct;
  };
  const std::vector<Run> runs = {
      {"ppo", golden_ppo_yaml(""), golden_ppo_direct(golden_ppo_yaml(""))},
      {"sa_ppo", golden_ppo_yaml("sgld"), golden_ppo_direct(golden_ppo_yaml("sgld"))},
      {"atla_ppo", golden_atla_yaml(false), golden_atla_direct(golden_atla_yaml(false))},
  };
  for (const Run& run : runs) {
    SCOPED_TRACE(run.algorithm);
    const std::string dir = (scratch.path() / run.algorithm).string();
    TestHost host;
    auto trainer = algorithms::make_trainer(run.algorithm, golden_setup(kGoldenTask, run.yaml));
    const auto& on = dynamic_cast<const OnPolicyTrainer&>(*trainer);
    const long steps = on.steps_per_iteration();
    const long updates = on.iterations();
    const TrainerState layout = trainer->checkpoint();
    auto c = LearnerCoordinator::make(std::move(trainer), settings_with(dir), host);
    c->start();
    ASSERT_EQ(host.grants_now(), 0u);  // nobody to grant to yet
    const StreamId actor{1, 77};
    c->on_status(status_of(actor), Clock::now());
    ASSERT_EQ(host.granted(actor), steps);  // the joiner takes the whole version
    GoldenActor golden(kGoldenTask);
    uint64_t sequence = 0;
    for (long k = 0; k < updates; ++k) {
      const PolicySnapshot s = host.policy();
      ASSERT_EQ(host.granted(actor), steps);
      algorithms::StepChunk chunk = golden.on_policy_chunk(s, steps, c->progress().iteration);
      const RolloutHeader h = header_of(actor, ++sequence, s, chunk);
      c->on_rollout(h, std::move(chunk), Clock::now());
    }
    EXPECT_EQ(host.rejected(), 0);
    EXPECT_EQ(host.finished_count(), 1);
    EXPECT_EQ(host.grants_now(), 0u);  // the final version: nothing more to step
    EXPECT_EQ(host.reports().size(), static_cast<size_t>(updates));
    EXPECT_EQ(c->progress().env_steps, static_cast<uint64_t>(steps * updates));
    const TrainerState saved = algorithms::read_trainer_state(dir, layout);
    EXPECT_EQ(checkpoint_hash(saved), run.direct);
    // The curve: a header and one row per update.
    const std::string csv = read_file(dir + "/train_stats.csv");
    EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), updates + 1);
    EXPECT_TRUE(c->status().done);
  }
}

struct PpoRun {
  TestHost host;
  std::unique_ptr<LearnerCoordinator> coordinator;
  PpoTestActor actor;
  long steps = 0;
  explicit PpoRun(algorithms::CoordinatorSettings settings = settings_with()) {
    auto trainer = algorithms::make_trainer("ppo", golden_setup(kGoldenTask, golden_ppo_yaml("")));
    steps = dynamic_cast<const OnPolicyTrainer&>(*trainer).steps_per_iteration();
    coordinator = LearnerCoordinator::make(std::move(trainer), std::move(settings), host);
    coordinator->start();
  }
  // `steps` steps of the current version from `stream` as chunk `sequence`.
  void deliver(const StreamId& stream, uint64_t sequence, long total_steps,
               Clock::time_point now = Clock::now()) {
    const PolicySnapshot s = host.policy();
    algorithms::StepChunk chunk = actor.chunk(s, static_cast<int>(total_steps / 2));
    const RolloutHeader h = header_of(stream, sequence, s, chunk);
    coordinator->on_rollout(h, std::move(chunk), now);
  }
};

TEST(LearnerCoordinator, GrantsAreSplitOverTheLiveActorsAndOnlyTheirStepsAreTaken) {
  PpoRun run;
  const StreamId a{1, 10}, b{2, 20};
  const Clock::time_point t0 = Clock::now();
  run.coordinator->on_status(status_of(a), t0);
  run.coordinator->on_status(status_of(b), t0);
  EXPECT_EQ(run.host.granted(a), run.steps / 2);
  EXPECT_EQ(run.host.granted(b), run.steps / 2);
  // An actor whose env copies do not divide the iteration is refused.
  run.coordinator->on_status(status_of({3, 30}, 3), t0);
  EXPECT_EQ(run.host.rejected("actor_status.envs"), 1);
  EXPECT_EQ(run.coordinator->status().live_actors, 2u);

  run.deliver(a, 1, run.steps / 2);
  EXPECT_EQ(run.coordinator->status().received_steps, run.steps / 2);
  EXPECT_EQ(run.host.rejected(), 1);
  // The same chunk number again, another learner's epoch, an old version, the wrong sizes, an
  // actor without a grant, steps beyond a grant: each refused by kind, none counted.
  run.deliver(a, 1, run.steps / 2);
  EXPECT_EQ(run.host.rejected("duplicate_rollout"), 1);
  {
    const PolicySnapshot s = run.host.policy();
    algorithms::StepChunk chunk = run.actor.chunk(s, 4);
    RolloutHeader h = header_of(b, 1, s, chunk);
    h.learner_epoch = kEpoch + 1;
    run.coordinator->on_rollout(h, chunk, t0);
    EXPECT_EQ(run.host.rejected("stale_epoch"), 1);
    h = header_of(b, 2, s, chunk);
    h.policy_version = s.version + 3;
    run.coordinator->on_rollout(h, chunk, t0);
    EXPECT_EQ(run.host.rejected("stale_rollout"), 1);
    h = header_of(b, 3, s, chunk);
    h.observation_size = 5;
    run.coordinator->on_rollout(h, chunk, t0);
    EXPECT_EQ(run.host.rejected("rollout"), 1);
  }
  run.deliver({9, 90}, 1, 8);
  EXPECT_EQ(run.host.rejected("ungranted_rollout"), 1);
  run.deliver(a, 2, 2);
  EXPECT_EQ(run.host.rejected("over_grant_rollout"), 1);
  EXPECT_EQ(run.coordinator->status().received_steps, run.steps / 2);
  EXPECT_TRUE(run.host.reports().empty());
  // The other half completes the iteration: the next version is granted to both again.
  run.deliver(b, 4, run.steps / 2);
  ASSERT_EQ(run.host.reports().size(), 1u);
  EXPECT_EQ(run.host.reports()[0].env_steps, static_cast<uint64_t>(run.steps));
  EXPECT_EQ(run.host.policy().version, 1u);
  EXPECT_EQ(run.host.granted(a) + run.host.granted(b), run.steps);
}

TEST(LearnerCoordinator, ADeadStalledOrRestartedActorsStepsGoToTheOthers) {
  PpoRun run;
  const StreamId a{1, 10}, b{2, 20};
  const Clock::time_point t0 = Clock::now();
  const auto at = [&](double s) {
    return t0 + std::chrono::duration_cast<Clock::duration>(duration<double>(s));
  };
  run.coordinator->on_status(status_of(a), at(0));
  run.coordinator->on_status(status_of(b), at(0));
  run.deliver(a, 1, run.steps / 2, at(0.5));
  // b is silent past actor_timeout (2 s): dead, its half is a's.
  run.coordinator->on_status(status_of(a), at(1.5));
  run.coordinator->check_actors(at(1.9));
  EXPECT_EQ(run.coordinator->status().actor_deaths, 0);
  run.coordinator->check_actors(at(2.5));
  EXPECT_EQ(run.coordinator->status().actor_deaths, 1);
  EXPECT_EQ(run.coordinator->status().live_actors, 1u);
  EXPECT_EQ(run.host.granted(a), run.steps);
  EXPECT_EQ(run.host.granted(b), 0);
  // b's late chunk is not taken (its grant shrank to the nothing it delivered); a's completes the iteration.
  run.deliver(b, 1, run.steps / 2, at(2.6));
  EXPECT_EQ(run.host.rejected("over_grant_rollout"), 1);
  run.deliver(a, 2, run.steps / 2, at(2.7));
  ASSERT_EQ(run.host.reports().size(), 1u);
  // Each join shared the version again, and the death once more.
  EXPECT_EQ(run.host.reports()[0].regrants, 3u);

  // Alive but delivering nothing for stall_timeout (5 s): stalled, its grant is given again.
  const size_t before = run.host.policies();
  run.coordinator->on_status(status_of(a), at(8.0));
  run.coordinator->check_actors(at(8.1));
  EXPECT_EQ(run.coordinator->status().stalls, 1);
  EXPECT_GT(run.host.policies(), before);  // the grant published again
  EXPECT_EQ(run.host.granted(a), run.steps);

  // A restart: actor 1 in a new epoch replaces its predecessor and takes its grant.
  const StreamId a2{1, 11};
  run.coordinator->on_status(status_of(a2), at(8.2));
  EXPECT_EQ(run.coordinator->status().live_actors, 1u);
  EXPECT_EQ(run.coordinator->status().actor_deaths, 2);
  EXPECT_EQ(run.host.granted(a2), run.steps);
  run.deliver(a2, 1, run.steps, at(8.3));
  EXPECT_EQ(run.host.reports().size(), 2u);
}

TEST(LearnerCoordinator, AFailedActorStopsTheTrainingAndNothingMoreIsTaken) {
  PpoRun run;
  const StreamId a{1, 10};
  run.coordinator->on_status(status_of(a), Clock::now());
  ActorReport failed = status_of(a);
  failed.failed = true;
  failed.error = "the env diverged";
  run.coordinator->on_status(failed, Clock::now());
  EXPECT_EQ(run.host.failed_code(), 3);
  EXPECT_NE(run.host.failed_why().find("actor 1 failed (the env diverged)"), std::string::npos);
  run.deliver(a, 1, run.steps);
  EXPECT_TRUE(run.host.reports().empty());
  EXPECT_EQ(run.coordinator->status().received_steps, 0);
  EXPECT_TRUE(run.coordinator->status().failed);
}

TEST(LearnerCoordinator, TheStartGateAdmitsNobodyBeforeItOpensAndGivesUpAtItsTimeout) {
  std::atomic<bool> ready{false};
  algorithms::CoordinatorSettings s = settings_with();
  s.ready_to_start = [&] { return ready.load(); };
  s.start_condition = "the test's flag";
  s.start_timeout = 10;
  PpoRun opens(s);
  const Clock::time_point t0 = Clock::now();
  opens.coordinator->on_status(status_of({1, 10}), t0);
  EXPECT_EQ(opens.coordinator->status().live_actors, 0u);
  ready = true;
  opens.coordinator->on_status(status_of({1, 10}), t0);
  EXPECT_EQ(opens.coordinator->status().live_actors, 1u);
  opens.coordinator->check_actors(t0 + std::chrono::seconds(1));
  EXPECT_EQ(opens.host.failed_code(), 0);

  ready = false;
  PpoRun never(s);
  never.coordinator->check_actors(Clock::now() + std::chrono::seconds(5));
  EXPECT_EQ(never.host.failed_code(), 0);
  never.coordinator->check_actors(Clock::now() + std::chrono::seconds(11));
  EXPECT_EQ(never.host.failed_code(), 3);
  EXPECT_NE(never.host.failed_why().find("~start_timeout"), std::string::npos);
}

TEST(LearnerCoordinator, SaveAndLoadContinueTheRunAndABadCheckpointChangesNothing) {
  const ScratchDir scratch("coordinator_save");
  const std::string dir = (scratch.path() / "run").string();
  PpoRun first(settings_with(dir));
  const StreamId a{1, 10};
  first.coordinator->on_status(status_of(a), Clock::now());
  first.deliver(a, 1, first.steps);
  EXPECT_EQ(first.coordinator->save(dir), 1u);

  PpoRun second;
  second.coordinator->on_status(status_of(a), Clock::now());
  // A damaged state.json: refused with the file named, the run unchanged (version 0, its grant).
  const std::string bad = (scratch.path() / "bad").string();
  std::filesystem::create_directories(bad);
  std::filesystem::copy(dir, bad, std::filesystem::copy_options::recursive);
  write_file_atomically(bad + "/state.json", "{\"version\": ");
  EXPECT_THROW(second.coordinator->load(bad), InputError);
  EXPECT_EQ(second.coordinator->progress().version, 0u);
  second.coordinator->load(dir);
  EXPECT_EQ(second.coordinator->progress().version, 1u);
  EXPECT_EQ(second.coordinator->progress().env_steps, static_cast<uint64_t>(first.steps));
  // A load during the run starts the loaded version's iteration, granted to the live actors.
  EXPECT_EQ(second.host.policy().version, 1u);
  EXPECT_EQ(second.host.granted(a), second.steps);
  second.deliver(a, 1, second.steps);
  EXPECT_EQ(second.host.reports().size(), 1u);
  EXPECT_EQ(second.coordinator->progress().iteration, 2u);
}

TEST(LearnerCoordinator, CheckpointServicesStayUnderTheCheckpointDirectory) {
  const ScratchDir scratch("coordinator_paths");
  const std::string root = (scratch.path() / "ckpt").string();
  std::filesystem::create_directories(root);
  std::filesystem::create_symlink(scratch.path(), root + "/escape");
  using algorithms::allowed_checkpoint_path;
  EXPECT_EQ(allowed_checkpoint_path("", root, false),
            std::filesystem::weakly_canonical(root).string());
  EXPECT_NE(allowed_checkpoint_path(root + "/sub", root, false), "");
  EXPECT_EQ(allowed_checkpoint_path(root + "/../elsewhere", root, false), "");
  EXPECT_EQ(allowed_checkpoint_path(root + "/escape/x", root, false), "");
  EXPECT_EQ(allowed_checkpoint_path("/tmp/x", "", false), "");
  EXPECT_EQ(allowed_checkpoint_path("", "", true), "");
  EXPECT_EQ(allowed_checkpoint_path("/tmp/x", root, true), "/tmp/x");
}

TEST(LearnerCoordinator, BadSettingsAreRefusedNamingTheParameter) {
  TestHost host;
  algorithms::CoordinatorSettings s = settings_with();
  s.checkpoint_every = 0;
  auto trainer = algorithms::make_trainer("ppo", golden_setup(kGoldenTask, golden_ppo_yaml("")));
  try {
    LearnerCoordinator::make(std::move(trainer), s, host);
    FAIL() << "accepted checkpoint_every 0";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("~checkpoint_every"), std::string::npos);
  }
  s = settings_with();
  s.credits_interval = -1;
  try {
    LearnerCoordinator::make(
        algorithms::make_trainer("ppo", golden_setup(kGoldenTask, golden_ppo_yaml(""))), s, host);
    FAIL() << "accepted credits_interval -1";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("~credits_interval"), std::string::npos);
  }
}

// ---- off-policy ---------------------------------------------------------------------------

// Step credits go to every actor in one message, and a change came with every chunk: they are
// published at most every credits_interval, a change in between left pending and sent by the
// next event after it (here the actors check). With 0, one message per change as before.
TEST(LearnerCoordinator, StepCreditsArePublishedAtMostEveryCreditsInterval) {
  const StreamId a{1, 10}, b{2, 20}, c3{3, 30};
  auto run = [&](double interval, bool wait_past_it) {
    TestHost host;
    algorithms::CoordinatorSettings s = settings_with();
    s.credits_interval = interval;
    // A warm-up long enough that every join gets credit (a change to publish).
    std::string yaml = golden_ddpg_yaml("");
    yaml.replace(yaml.find("warmup_steps: 64"), 16, "warmup_steps: 9000");
    yaml.replace(yaml.find("total_steps: 256"), 16, "total_steps: 10000");
    auto c = LearnerCoordinator::make(
        algorithms::make_trainer("ddpg", golden_setup(kGoldenTask, yaml)), s, host);
    c->start();
    const int at_start = host.credit_messages();
    for (const StreamId& x : {a, b, c3}) c->on_status(status_of(x), Clock::now());
    const int after_joins = host.credit_messages() - at_start;
    if (wait_past_it) std::this_thread::sleep_for(std::chrono::duration<double>(interval * 5));
    c->check_actors(Clock::now());
    const int after_check = host.credit_messages() - at_start;
    const size_t actors_in_last = host.credits().size();
    c->stop();
    return std::make_tuple(after_joins, after_check, actors_in_last);
  };
  // 30 s: the first join's credit goes out at once, the next two wait (the check comes too soon).
  auto [joins, checked, last] = run(30.0, false);
  EXPECT_LE(joins, 1);
  EXPECT_EQ(checked, joins);
  // 10 ms and a wait past it: the pending change goes out, with all three actors' credit.
  std::tie(joins, checked, last) = run(0.01, true);
  EXPECT_LE(joins, 1);
  EXPECT_EQ(checked, joins + 1);
  EXPECT_EQ(last, 3u);
  // 0: every change its message.
  std::tie(joins, checked, last) = run(0.0, false);
  EXPECT_EQ(joins, 3);
  EXPECT_EQ(last, 3u);
}

// DDPG's golden run through a coordinator with two actors stepping only as far as their credit:
// actor 2 goes silent, its credit returns to actor 1, which steps the run to its end; the
// update thread keeps the limiter's ratio, and the run ends once, with its checkpoint.
TEST(LearnerCoordinator, OffPolicyCreditsPaceTheActorsAndTheRunEnds) {
  const ScratchDir scratch("coordinator_ddpg");
  const std::string dir = (scratch.path() / "run").string();
  TestHost host;
  auto trainer = algorithms::make_trainer("ddpg", golden_setup(kGoldenTask, golden_ddpg_yaml("")));
  const auto& off = dynamic_cast<const OffPolicyTrainer&>(*trainer);
  const int64_t total = off.total_steps();
  const double per_step = off.settings().updates_per_step;
  const int64_t warmup = off.settings().warmup_steps;
  const TrainerState layout = trainer->checkpoint();
  auto c = LearnerCoordinator::make(std::move(trainer), settings_with(dir), host);
  c->start();
  const StreamId a{1, 10}, b{2, 20};
  // b joins first and takes a share of the warm-up's credit that it will never use.
  c->on_status(status_of(b), Clock::now());
  c->on_status(status_of(a), Clock::now());
  // Credit messages are paced (credits_interval): when b's join goes out alone, b may hold all
  // the warm-up's credit and a's join changes nothing to send.
  ASSERT_TRUE(host.wait_until([&] { return host.credits().count(b) > 0; }, 10));
  EXPECT_GT(host.credits().at(b), 0);
  const int64_t a_before = host.credits().count(a) ? host.credits().at(a) : 0;
  // A chunk without transitions is refused.
  {
    algorithms::StepChunk empty;
    RolloutHeader h;
    h.stream = b;
    h.sequence = 1;
    h.learner_epoch = kEpoch;
    h.observation_size = 4;
    h.action_size = 1;
    c->on_rollout(h, empty, Clock::now());
    EXPECT_EQ(host.rejected("rollout.transitions"), 1);
  }
  // b goes silent: dead at the next check after actor_timeout; its credit is a's to use.
  const Clock::time_point later = Clock::now() + std::chrono::seconds(3);
  c->on_status(status_of(a), later);
  c->check_actors(later + milliseconds(100));
  EXPECT_EQ(c->status().actor_deaths, 1);
  // Not the message before b's death, which may name b alone too.
  ASSERT_TRUE(host.wait_until(
      [&] { return host.credits().size() == 1 && host.credits().count(a) == 1; }, 10));
  EXPECT_EQ(host.credits().count(b), 0u);
  EXPECT_GT(host.credits().at(a), a_before);  // what b held

  GoldenActor golden(kGoldenTask);
  int64_t stepped = 0;
  uint64_t sequence = 0;
  const Clock::time_point deadline = Clock::now() + std::chrono::seconds(60);
  while (host.finished_count() == 0 && Clock::now() < deadline) {
    const auto credits = host.credits();
    const auto it = credits.find(a);
    if (it == credits.end() || stepped + 32 > it->second) {
      host.wait_until([&] { return host.finished_count() > 0 || host.credits()[a] >= stepped + 32; },
                      1.0);
      continue;
    }
    const PolicySnapshot s = host.policy();
    algorithms::StepChunk chunk = golden.off_policy_chunk(s);
    const RolloutHeader h = header_of(a, ++sequence, s, chunk);
    c->on_rollout(h, std::move(chunk), later);
    stepped += 32;
    c->on_status(status_of(a, 2, static_cast<uint64_t>(stepped)), later);
  }
  ASSERT_EQ(host.finished_count(), 1) << "the run did not end";
  EXPECT_EQ(host.rejected(), 1);
  EXPECT_GE(c->progress().env_steps, static_cast<uint64_t>(total));
  EXPECT_LT(c->progress().env_steps, static_cast<uint64_t>(total + 32));
  const std::vector<TrainingReport> reports = host.reports();
  ASSERT_FALSE(reports.empty());
  const TrainingReport& last = reports.back();
  EXPECT_EQ(last.env_steps, c->progress().env_steps);
  EXPECT_NEAR(static_cast<double>(last.updates),
              per_step * static_cast<double>(last.env_steps - warmup), 1.0);
  // The final checkpoint holds the run's end.
  const TrainerState saved = algorithms::read_trainer_state(dir, layout);
  EXPECT_EQ(saved.state.at("env_steps").get<uint64_t>(), c->progress().env_steps);
  c->stop();
}

}  // namespace
}  // namespace sa_rl::test
