#include "sa_rl/envs/vector_env.h"

#include <stdexcept>

#include "sa_rl/common/error.h"

namespace sa_rl::envs {

VectorEnv::VectorEnv(const std::string& name, int num_envs, uint64_t seed, int threads,
                     const EnvOptions& options)
    : VectorEnv([&name](const EnvOptions& o) { return make_env(name, o); }, num_envs, seed, threads,
                options) {}

VectorEnv::VectorEnv(const EnvFactory& make, int num_envs, uint64_t seed, int threads,
                     const EnvOptions& options)
    : pool_(std::max(1, std::min(threads, num_envs))) {
  if (num_envs < 1)
    throw InputError("num_envs: expected at least 1, got " + std::to_string(num_envs));
  const Rng base(seed);
  for (int i = 0; i < num_envs; ++i) {
    envs_.push_back(make(options));
    seeds_.push_back(base.split(static_cast<uint64_t>(i)));
  }
  returns_.assign(num_envs, 0.0);
  lengths_.assign(num_envs, 0);
}

Eigen::MatrixXd VectorEnv::reset() {
  Eigen::MatrixXd obs(size(), observation_size());
  pool_.parallel_for(size(), [&](int i) {
    obs.row(i) = envs_[i]->reset(seeds_[i].next_u64()).transpose();
    returns_[i] = 0;
    lengths_[i] = 0;
  });
  return obs;
}

VectorStep VectorEnv::step(const Eigen::MatrixXd& actions) {
  if (actions.rows() != size() || actions.cols() != action_size()) {
    throw std::invalid_argument("vector env: actions must be " + std::to_string(size()) + " x " +
                                std::to_string(action_size()));
  }
  VectorStep out;
  out.observations.resize(size(), observation_size());
  out.final_observations = Eigen::MatrixXd::Zero(size(), observation_size());
  out.rewards.resize(size());
  out.terminated.assign(size(), 0);
  out.truncated.assign(size(), 0);
  std::vector<uint8_t> ended(size(), 0);
  pool_.parallel_for(size(), [&](int i) {
    StepResult r = envs_[i]->step(actions.row(i).transpose());
    out.rewards(i) = r.reward;
    out.terminated[i] = r.terminated;
    out.truncated[i] = r.truncated;
    returns_[i] += r.reward;
    lengths_[i] += 1;
    if (r.terminated || r.truncated) {
      out.final_observations.row(i) = r.observation.transpose();
      out.observations.row(i) = envs_[i]->reset(seeds_[i].next_u64()).transpose();
      ended[i] = 1;
    } else {
      out.observations.row(i) = r.observation.transpose();
    }
  });
  // Episode records in copy order, whatever the thread schedule.
  for (int i = 0; i < size(); ++i) {
    if (!ended[i]) continue;
    out.finished.push_back({i, returns_[i], lengths_[i], out.terminated[i] != 0});
    returns_[i] = 0;
    lengths_[i] = 0;
  }
  return out;
}

}  // namespace sa_rl::envs
