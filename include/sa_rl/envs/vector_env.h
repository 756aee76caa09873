#pragma once

// N copies of one task, stepped together on a thread pool, with auto-reset. Copy i draws its
// episode seeds from its own stream (Rng(seed).split(i)), so results do not depend on the number
// of threads and equal stepping the copies one by one.

#include <memory>
#include <vector>

#include "sa_rl/common/rng.h"
#include "sa_rl/common/thread_pool.h"
#include "sa_rl/envs/env.h"

namespace sa_rl::envs {

struct FinishedEpisode {
  int env = 0;
  double episode_return = 0;
  int length = 0;
  bool terminated = false;  // false: truncated
};

struct VectorStep {
  // Row i: the next observation of copy i (the first of a new episode after an auto-reset).
  Eigen::MatrixXd observations;
  Eigen::VectorXd rewards;
  std::vector<uint8_t> terminated, truncated;
  // Row i, where copy i's episode ended this step: its last observation (for bootstrapping).
  Eigen::MatrixXd final_observations;
  std::vector<FinishedEpisode> finished;
};

class VectorEnv {
 public:
  VectorEnv(const std::string& name, int num_envs, uint64_t seed, int threads,
            const EnvOptions& options = {});
  // Copies made by `make` (e.g. algorithms::task_factory: a task wrapped in its adversary MDP).
  VectorEnv(const EnvFactory& make, int num_envs, uint64_t seed, int threads,
            const EnvOptions& options = {});

  int size() const { return static_cast<int>(envs_.size()); }
  int observation_size() const { return envs_.front()->observation_size(); }
  int action_size() const { return envs_.front()->action_size(); }
  int num_actions() const { return envs_.front()->num_actions(); }
  const Env& env(int i) const { return *envs_[i]; }
  Env& env(int i) { return *envs_[i]; }

  Eigen::MatrixXd reset();
  // actions: size() x action_size(). Throws std::invalid_argument on a wrong shape or NaN.
  VectorStep step(const Eigen::MatrixXd& actions);

 private:
  std::vector<std::unique_ptr<Env>> envs_;
  std::vector<Rng> seeds_;
  std::vector<double> returns_;
  std::vector<int> lengths_;
  ThreadPool pool_;
};

}  // namespace sa_rl::envs
