// rostest (test/ros/hosts_cut.test, run through `SA_RL_NETNS_HOST=3 in_netns.sh --rostest`,
// which binds the master to 10.200.3.1): a learner host (this machine) and two actor hosts,
// "hosts" 3 and 4 of test/ros/in_netns.sh, each a network namespace that reaches this machine
// through a veth pair of its own (not host 1: train_netns.test may be using it). Host 4 is cut
// off: its link goes down and both its actors die at once. Training must go on from host 3
// within the learner's stall timeout, host 4's actors (new processes) must rejoin once its link
// is back, and every iteration must hold exactly its steps. Where namespaces cannot be made (no
// CAP_NET_ADMIN) the test is skipped, saying why.
#include <diagnostic_msgs/DiagnosticArray.h>
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <set>

#include "child_process.h"
#include "sa_rl/Rollout.h"
#include "sa_rl/TrainStats.h"
#include "sa_rl/common/auth.h"

namespace sa_rl {
namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

constexpr int kSteps = 1024;
constexpr double kStallTimeout = 3.0;

std::string source(const std::string& relative) {
  return std::string(SA_RL_SOURCE_DIR) + "/" + relative;
}

int run(const std::string& command) { return std::system(command.c_str()); }

struct Graph {
  Graph() {
    stats_sub = nh.subscribe<TrainStats>("train_stats", 1000, [this](const TrainStats::ConstPtr& m) {
      std::lock_guard<std::mutex> lock(mutex);
      stats.push_back({Clock::now(), *m});
    });
    rollout_sub = nh.subscribe<Rollout>("rollouts", 10000, [this](const Rollout::ConstPtr& m) {
      std::lock_guard<std::mutex> lock(mutex);
      epochs_seen[m->actor_id].insert(m->actor_epoch);
    });
    diagnostics_sub = nh.subscribe<diagnostic_msgs::DiagnosticArray>(
        "/diagnostics", 1000, [this](const diagnostic_msgs::DiagnosticArray::ConstPtr& a) {
          std::lock_guard<std::mutex> lock(mutex);
          for (const auto& status : a->status) {
            if (status.name.find("learner") == std::string::npos) continue;
            for (const auto& kv : status.values)
              if (kv.key == "live_actors") live_actors = std::stol(kv.value);
          }
        });
  }
  bool wait(double seconds, const std::function<bool()>& done) {
    const auto deadline = Clock::now() + std::chrono::duration<double>(seconds);
    while (Clock::now() < deadline) {
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (done()) return true;
      }
      ros::WallDuration(0.02).sleep();
    }
    std::lock_guard<std::mutex> lock(mutex);
    return done();
  }
  uint64_t iteration() const { return stats.empty() ? 0 : stats.back().msg.iteration; }

  struct Stat {
    Clock::time_point at;
    TrainStats msg;
  };
  ros::NodeHandle nh;
  std::mutex mutex;
  std::vector<Stat> stats;
  std::map<uint32_t, std::set<uint64_t>> epochs_seen;  // actor id -> process epochs
  long live_actors = -1;
  // Last, so destroyed first: a callback under way finishes before the data it fills goes
  // (ASan found one pushing into a destroyed vector after a test's end).
  ros::Subscriber stats_sub, rollout_sub, diagnostics_sub;
};

TEST(HostsCut, AnActorHostCutOffLeavesTrainingToTheOtherAndRejoins) {
  const std::string script = source("test/ros/in_netns.sh");
  const fs::path dir = fs::temp_directory_path() / ("sa_rl_hosts_cut_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  // Host 4's namespace and veth are made here and removed at the end (host 3's are the
  // rostest's); without the privilege, in_netns.sh writes why and the test is skipped.
  struct Hosts {
    std::string script;
    ~Hosts() {
      // (SA_RL_NETNS_KEEP, set by the rostest mode for host 3, is not for host 4.)
      if (run("SA_RL_NETNS_KEEP=0 SA_RL_NETNS_HOST=4 bash " + script + " --down") != 0)
        ADD_FAILURE() << "host 4 down";
    }
  } hosts{script};
  for (int host : {3, 4}) {
    const std::string status = (dir / ("host" + std::to_string(host) + ".status")).string();
    run("SA_RL_NETNS_HOST=" + std::to_string(host) + " SA_RL_NETNS_STATUS=" + status + " bash " +
        script + " --up");
    std::ifstream in(status);
    std::string s;
    std::getline(in, s);
    if (s != "ok") GTEST_SKIP() << "no network namespaces here: " << (s.empty() ? status : s);
  }
  // One key for the three hosts, as on separate machines (the namespaces reach the master by
  // another address, so their default key files would be other files).
  const std::string key = (dir / "graph.key").string();
  auth::Key::create(key);

  auto learner_argv = std::vector<std::string>{
      LEARNER_NODE, "__name:=learner", "_env:=InvertedPendulum-v2",
      "_config:=" + source("config/ppo/InvertedPendulum-v2.yaml"), "_iterations:=400",
      "_steps_per_iteration:=" + std::to_string(kSteps),
      "_stall_timeout:=" + std::to_string(kStallTimeout), "_actor_timeout:=1.0",
      "_auth_key_file:=" + key};
  auto actor_argv = [&](int id, int host) {
    return std::vector<std::string>{"/usr/bin/env",
                                    "SA_RL_NETNS_HOST=" + std::to_string(host),
                                    "SA_RL_NETNS_MASTER_HOST=3",
                                    "SA_RL_NETNS_STATUS=" + (dir / "actors.status").string(),
                                    "bash",
                                    script,
                                    ACTOR_NODE,
                                    "__name:=actor" + std::to_string(id),
                                    "_env:=InvertedPendulum-v2",
                                    "_envs:=4",
                                    "_seed:=" + std::to_string(id + 1),
                                    "_actor_id:=" + std::to_string(id),
                                    "_chunk_steps:=16",
                                    "_auth_key_file:=" + key};
  };
  Graph g;
  test::ChildProcess learner(learner_argv, "hosts_cut_learner");
  std::vector<std::unique_ptr<test::ChildProcess>> actors;
  for (int id = 0; id < 4; ++id)
    actors.push_back(std::make_unique<test::ChildProcess>(actor_argv(id, id < 2 ? 3 : 4),
                                                          "hosts_cut_actor" + std::to_string(id)));
  ASSERT_TRUE(g.wait(90, [&] { return g.live_actors == 4 && g.iteration() >= 3; }))
      << "the four actors never trained together (learner log: " << learner.log() << ")";

  // The cut: host 4's link down, both its actors gone at once.
  const uint64_t before_cut = [&] {
    std::lock_guard<std::mutex> lock(g.mutex);
    return g.iteration();
  }();
  ASSERT_EQ(run("SA_RL_NETNS_HOST=4 bash " + script + " --cut"), 0);
  actors[2]->kill();
  actors[3]->kill();
  const auto cut = Clock::now();
  // The iteration under way is finished by host 3 once the learner takes host 4's actors as
  // gone (~actor_timeout) or regrants their share (~stall_timeout); then training goes on.
  ASSERT_TRUE(g.wait(60, [&] { return g.iteration() >= before_cut + 3; })) << "training stopped";
  double first_after = 0;
  {
    std::lock_guard<std::mutex> lock(g.mutex);
    for (const Graph::Stat& s : g.stats) {
      if (s.at > cut) {
        first_after = std::chrono::duration<double>(s.at - cut).count();
        break;
      }
    }
  }
  // The learner's /diagnostics (1 Hz) say so too.
  EXPECT_TRUE(g.wait(10, [&] { return g.live_actors == 2; })) << "live_actors " << g.live_actors;
  EXPECT_LE(first_after, kStallTimeout + 2.0)
      << "the first iteration after the cut took " << first_after << " s";

  // Host 4 comes back: its link up, its actors started again (new processes, new epochs).
  ASSERT_EQ(run("SA_RL_NETNS_HOST=4 bash " + script + " --restore"), 0);
  std::map<uint32_t, size_t> epochs_before;
  {
    std::lock_guard<std::mutex> lock(g.mutex);
    for (uint32_t id : {2u, 3u}) epochs_before[id] = g.epochs_seen[id].size();
  }
  actors[2] = std::make_unique<test::ChildProcess>(actor_argv(2, 4), "hosts_cut_actor2_again");
  actors[3] = std::make_unique<test::ChildProcess>(actor_argv(3, 4), "hosts_cut_actor3_again");
  ASSERT_TRUE(g.wait(60, [&] {
    return g.live_actors == 4 && g.epochs_seen[2].size() > epochs_before[2] &&
           g.epochs_seen[3].size() > epochs_before[3];
  })) << "host 4's actors did not rejoin";
  const uint64_t rejoined = [&] {
    std::lock_guard<std::mutex> lock(g.mutex);
    return g.iteration();
  }();
  EXPECT_TRUE(g.wait(60, [&] { return g.iteration() >= rejoined + 3; })) << "training stopped";

  std::lock_guard<std::mutex> lock(g.mutex);
  for (const Graph::Stat& s : g.stats)
    EXPECT_EQ(s.msg.env_steps, s.msg.iteration * static_cast<uint64_t>(kSteps))
        << "iteration " << s.msg.iteration;
  EXPECT_TRUE(learner.running());
  std::printf("cut after iteration %lu; first iteration after it in %.2f s; rejoined by %lu; %lu "
              "iterations, all exact\n",
              static_cast<unsigned long>(before_cut), first_after,
              static_cast<unsigned long>(rejoined), static_cast<unsigned long>(g.iteration()));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace sa_rl

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_hosts_cut");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  return RUN_ALL_TESTS();
}
