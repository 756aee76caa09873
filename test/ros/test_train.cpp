// rostest: a short PPO run through the real learner and actor nodes.
#include <diagnostic_msgs/DiagnosticArray.h>
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <mutex>

#include "sa_rl/PolicyParams.h"
#include "sa_rl/Rollout.h"
#include "sa_rl/TrainStats.h"
#include "sa_rl/ros/conversions.h"

namespace sa_rl::ros_bridge {
namespace {

TEST(Train, PpoThroughTheGraphLearnsAndCountsStepsExactly) {
  ros::NodeHandle nh, pnh("~");
  int iterations = 20, steps = 1024;
  pnh.param("iterations", iterations, 20);
  pnh.param("steps_per_iteration", steps, 1024);
  // Actors in a network namespace (train_netns.test): skip, saying why, where the machine does
  // not allow creating one; otherwise check that they really advertise the other address.
  std::string netns_status, netns_script, remote_host;
  std::vector<std::string> remote_nodes;
  pnh.param<std::string>("netns_status", netns_status, "");
  pnh.param<std::string>("netns_script", netns_script, "");
  pnh.param<std::string>("remote_host", remote_host, "");
  pnh.param("remote_nodes", remote_nodes, {});
  struct NetnsDown {
    std::string script;
    ~NetnsDown() {
      if (!script.empty() && std::system((script + " --down").c_str()) != 0) {
        ADD_FAILURE() << script << " --down failed";
      }
    }
  } netns_down;
  if (!netns_status.empty()) {
    std::string status;
    for (int i = 0; i < 100 && status.empty(); ++i) {
      std::ifstream in(netns_status);
      std::getline(in, status);
      if (status.empty()) ros::WallDuration(0.1).sleep();
    }
    ASSERT_FALSE(status.empty()) << "in_netns.sh wrote no status to " << netns_status;
    if (status != "ok") GTEST_SKIP() << status;
    netns_down.script = netns_script;
  }
  int expect_actors = 0;
  pnh.param("expect_actors", expect_actors, 0);
  // train_slow_update.test: updates longer than the learner's ~actor_timeout, and no actor taken
  // as dead for it (the learner's actor_deaths on /diagnostics; -1: not checked).
  bool learns = true;
  double min_update_seconds = 0;
  int max_actor_deaths = -1;
  pnh.param("learns", learns, true);
  pnh.param("min_update_seconds", min_update_seconds, 0.0);
  pnh.param("max_actor_deaths", max_actor_deaths, -1);
  std::mutex m;
  long actor_deaths = -1;  // the most the learner reported
  ros::Subscriber diagnostics = nh.subscribe<diagnostic_msgs::DiagnosticArray>(
      "/diagnostics", 100, [&](const diagnostic_msgs::DiagnosticArray::ConstPtr& a) {
        for (const auto& status : a->status) {
          if (status.name.find("learner") == std::string::npos) continue;
          for (const auto& kv : status.values) {
            std::lock_guard<std::mutex> lock(m);
            if (kv.key == "actor_deaths")
              actor_deaths = std::max(actor_deaths, std::stol(kv.value));
          }
        }
      });
  std::vector<TrainStats> stats;
  std::vector<uint64_t> versions;
  std::vector<PolicyParams> granted;  // the versions that carried grants, in order
  bool well_formed = true;
  ros::Subscriber s1 =
      nh.subscribe<TrainStats>("train_stats", 100, [&](const TrainStats::ConstPtr& msg) {
        std::lock_guard<std::mutex> lock(m);
        stats.push_back(*msg);
      });
  ros::Subscriber s2 =
      nh.subscribe<PolicyParams>("policy", 10, [&](const PolicyParams::ConstPtr& msg) {
        std::lock_guard<std::mutex> lock(m);
        versions.push_back(msg->version);
        if (!msg->share_actor_ids.empty()) granted.push_back(*msg);  // the last version has none
        try {
          snapshot_from_msg(*msg);
        } catch (const std::exception&) {
          well_formed = false;
        }
      });
  // Done when the last iteration's stats and the policy it made have both arrived (TrainStats is
  // latched, so a test node that connects late still sees it; it may miss earlier ones, which the
  // checks allow). They come on two topics, in either order: the policy can land after the stats.
  const ros::Time deadline = ros::Time::now() + ros::Duration(200);
  for (;;) {
    {
      std::lock_guard<std::mutex> lock(m);
      if (!stats.empty() && static_cast<int>(stats.back().iteration) >= iterations &&
          !versions.empty() && versions.back() >= static_cast<uint64_t>(iterations))
        break;
    }
    ASSERT_LT(ros::Time::now(), deadline) << "training did not finish in time";
    ros::Duration(0.1).sleep();
  }
  for (const std::string& node : remote_nodes) {
    XmlRpc::XmlRpcValue request, response, payload;
    request[0] = ros::this_node::getName();
    request[1] = node;
    ASSERT_TRUE(ros::master::execute("lookupNode", request, response, payload, false)) << node;
    EXPECT_NE(static_cast<std::string>(payload).find("//" + remote_host + ":"), std::string::npos)
        << node << " is at " << static_cast<std::string>(payload);
  }
  if (max_actor_deaths >= 0) ros::WallDuration(1.5).sleep();  // the learner's last diagnostics
  std::lock_guard<std::mutex> lock(m);
  EXPECT_TRUE(well_formed);
  if (max_actor_deaths >= 0) {
    ASSERT_GE(actor_deaths, 0) << "no actor_deaths from the learner on /diagnostics";
    EXPECT_LE(actor_deaths, max_actor_deaths) << "actors taken as dead";
  }
  for (const TrainStats& st : stats) {
    if (min_update_seconds > 0)
      std::printf("iteration %lu: update %.2f s\n", static_cast<unsigned long>(st.iteration),
                  st.update_seconds);
    EXPECT_GE(st.update_seconds, min_update_seconds)
        << "iteration " << st.iteration << ": the update is meant to outlast ~actor_timeout";
  }
  ASSERT_GE(versions.size(), 1u);
  // A version is published again when its grants change (an actor joined or left).
  for (size_t i = 1; i < versions.size(); ++i)
    EXPECT_GE(versions[i], versions[i - 1]) << "versions never go back";
  EXPECT_GE(versions.back(), static_cast<uint64_t>(iterations));
  // train.launch actors:=N: once all N actors were in, a version's steps went to N actors, each
  // a positive share, together the iteration's. Not necessarily the last version: on a loaded
  // machine an actor can start when the short training is half over, or be taken as dead near
  // its end (a CI beside two trainings: the last version's grants went to 4 of 5).
  if (expect_actors > 0) {
    std::map<uint32_t, long> widest;  // the grants of the last version with the most actors
    for (const PolicyParams& p : granted) {
      std::map<uint32_t, long> steps_of_actor;
      for (size_t k = 0; k < p.share_actor_ids.size(); ++k)
        steps_of_actor[p.share_actor_ids[k]] += p.share_steps[k];
      if (steps_of_actor.size() >= widest.size()) widest = steps_of_actor;
    }
    EXPECT_EQ(static_cast<int>(widest.size()), expect_actors) << "actors with a grant";
    long total = 0;
    for (const auto& [actor, n] : widest) {
      EXPECT_LT(actor, static_cast<uint32_t>(expect_actors)) << "actor ids 0..N-1";
      EXPECT_GT(n, 0);
      total += n;
    }
    EXPECT_EQ(total, steps);
  }
  for (const TrainStats& st : stats) {
    EXPECT_EQ(st.env_steps, st.iteration * static_cast<uint64_t>(steps))
        << "exactly the configured steps";
  }
  // A random policy drops the pole within ~10 steps (mean return 7.7-8.5 in the first iteration
  // of every run seen); PPO must do much better by the end. NaN: no episode ended in the
  // iteration, i.e. the pole stayed up for the whole share.
  // SA-PPO through the graph: the regularizer is on, its eps ramps, and its time is part of the
  // update's; PPO reports none.
  bool expect_sa = false;
  double sa_eps = 0;
  pnh.param("expect_sa", expect_sa, false);
  pnh.param("sa_eps", sa_eps, 0.0);
  for (const TrainStats& st : stats) {
    if (!expect_sa) {
      EXPECT_EQ(st.sa_regularizer, 0.0);
      EXPECT_EQ(st.sa_seconds, 0.0);
      continue;
    }
    EXPECT_GT(st.sa_regularizer, 0.0) << "iteration " << st.iteration;
    EXPECT_GT(st.sa_eps, 0.0);
    EXPECT_LE(st.sa_eps, sa_eps + 1e-9);
    EXPECT_GT(st.sa_seconds, 0.0);
    EXPECT_LT(st.sa_seconds, st.update_seconds);
  }
  if (expect_sa) {
    EXPECT_NEAR(stats.back().sa_eps, sa_eps, 1e-9) << "eps reaches its target by the end";
    for (size_t i = 1; i < stats.size(); ++i) EXPECT_GE(stats[i].sa_eps, stats[i - 1].sa_eps);
  }
  // WocaR-PPO: each iteration reports its worst-attack value (TrainStats.q_mean); the run's
  // checkpoint holds the worst-Q networks beside the policy's.
  bool expect_worst_q = false;
  pnh.param("expect_worst_q", expect_worst_q, false);
  for (const TrainStats& st : stats) {
    if (expect_worst_q) {
      EXPECT_TRUE(std::isfinite(st.q_mean) && st.q_mean != 0.0) << "iteration " << st.iteration;
    } else {
      EXPECT_EQ(st.q_mean, 0.0);
    }
  }
  std::string checkpoint_dir;
  std::vector<std::string> checkpoint_files;
  pnh.param<std::string>("checkpoint_dir", checkpoint_dir, "");
  pnh.param("checkpoint_files", checkpoint_files, {});
  for (const std::string& f : checkpoint_files) {
    std::ifstream in(checkpoint_dir + "/" + f);
    EXPECT_TRUE(in.good()) << checkpoint_dir << "/" << f << " missing from the checkpoint";
  }
  const double last = stats.back().mean_return;
  if (learns) {
    EXPECT_TRUE(!std::isfinite(last) || last > 50.0) << "final mean return " << last;
  }
  if (stats.front().iteration == 1) {
    EXPECT_LT(stats.front().mean_return, 40.0);
  }
}

}  // namespace
}  // namespace sa_rl::ros_bridge

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_train");
  ros::AsyncSpinner spinner(1);
  spinner.start();
  return RUN_ALL_TESTS();
}
