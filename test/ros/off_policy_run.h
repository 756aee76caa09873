#pragma once

// Shared by the rostests of an off-policy training through the graph (DDPG, DQN): what the test
// node sees of the run (the learner's reports, published policies, certificates, streamed
// rollouts, actor statuses, step credits) and the wait for its end (the final checkpoint written
// and the last published policy certified).

#include <ros/ros.h>

#include <algorithm>
#include <functional>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "sa_rl/ActorStatus.h"
#include "sa_rl/Certificate.h"
#include "sa_rl/PolicyParams.h"
#include "sa_rl/Rollout.h"
#include "sa_rl/StepCredits.h"
#include "sa_rl/TrainStats.h"
#include "sa_rl/algorithms/checkpoint.h"
#include "sa_rl/ros/conversions.h"

namespace sa_rl::test {

class OffPolicyRunRecorder {
 public:
  // `on_rollout` (called under the lock) adds a test's own checks of each streamed chunk.
  explicit OffPolicyRunRecorder(ros::NodeHandle& nh,
                                std::function<void(const Rollout&)> on_rollout = {})
      : on_rollout_(std::move(on_rollout)) {
    subscribers_.push_back(
        nh.subscribe<TrainStats>("train_stats", 1000, [this](const TrainStats::ConstPtr& msg) {
          std::lock_guard<std::mutex> lock(m);
          stats.push_back(*msg);
        }));
    subscribers_.push_back(
        nh.subscribe<PolicyParams>("policy", 100, [this](const PolicyParams::ConstPtr& msg) {
          std::lock_guard<std::mutex> lock(m);
          policies.push_back(*msg);
        }));
    subscribers_.push_back(
        nh.subscribe<Rollout>("rollouts", 1000, [this](const Rollout::ConstPtr& msg) {
          std::lock_guard<std::mutex> lock(m);
          if (!ros_bridge::rollout_problem(*msg).empty() ||
              msg->next_observations.size() != msg->observations.size())
            ++malformed;
          streaming.insert(msg->actor_id);
          rollout_steps += static_cast<long>(msg->steps) * msg->envs;
          if (on_rollout_) on_rollout_(*msg);
        }));
    subscribers_.push_back(
        nh.subscribe<Certificate>("certificate", 100, [this](const Certificate::ConstPtr& msg) {
          std::lock_guard<std::mutex> lock(m);
          certificates.push_back(*msg);
        }));
    // Each actor's own step count from its 2 Hz status: unlike the rollouts, which a test node
    // that connects late (a loaded machine starts it after a short run began) partly misses.
    subscribers_.push_back(
        nh.subscribe<ActorStatus>("actor_status", 1000, [this](const ActorStatus::ConstPtr& msg) {
          std::lock_guard<std::mutex> lock(m);
          uint64_t& steps = actor_steps[msg->actor_id];
          steps = std::max(steps, msg->env_steps);
        }));
    subscribers_.push_back(
        nh.subscribe<StepCredits>("step_credits", 1000, [this](const StepCredits::ConstPtr& msg) {
          std::lock_guard<std::mutex> lock(m);
          for (size_t k = 0; k < msg->actor_ids.size() && k < msg->allowed_steps.size(); ++k) {
            if (msg->allowed_steps[k] > 0) credited.insert(msg->actor_ids[k]);
            max_credit = std::max(max_credit, msg->allowed_steps[k]);
          }
        }));
  }

  // Until the run is over: the last report at or past total_steps (the run ends at the first
  // chunk boundary there), the final checkpoint recording its steps, and the last published
  // policy reported and certified. False after `seconds`.
  bool wait_until_finished(const std::string& checkpoint_dir, int total_steps, double seconds) {
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(seconds);
    while (ros::WallTime::now() < deadline) {
      {
        std::lock_guard<std::mutex> lock(m);
        if (finished(checkpoint_dir, total_steps)) return true;
      }
      ros::WallDuration(0.1).sleep();
    }
    return false;
  }

  std::mutex m;  // guards what follows
  std::vector<TrainStats> stats;
  std::vector<PolicyParams> policies;
  std::vector<Certificate> certificates;
  std::set<uint32_t> streaming;           // actors whose rollouts were seen
  long malformed = 0, rollout_steps = 0;  // rollouts failing the checks; steps they carry
  std::map<uint32_t, uint64_t> actor_steps;
  std::set<uint32_t> credited;  // actors the learner granted steps to
  uint64_t max_credit = 0;

 private:
  bool finished(const std::string& checkpoint_dir, int total_steps) const {
    if (stats.empty() || static_cast<int>(stats.back().env_steps) < total_steps) return false;
    try {
      if (algorithms::read_checkpoint(checkpoint_dir).state.at("env_steps") !=
          stats.back().env_steps)
        return false;
    } catch (const std::exception&) {
      return false;  // not written yet
    }
    return !policies.empty() && !certificates.empty() &&
           certificates.back().policy_version == policies.back().version &&
           stats.back().policy_version == policies.back().version;
  }

  std::function<void(const Rollout&)> on_rollout_;
  std::vector<ros::Subscriber> subscribers_;
};

}  // namespace sa_rl::test
