#include "sa_rl/algorithms/off_policy.h"

#include <algorithm>

#include "sa_rl/common/error.h"

namespace sa_rl::algorithms {

namespace {

class DdpgAlgorithm : public OffPolicyAlgorithm {
 public:
  DdpgAlgorithm(int observation_size, int action_size, const DdpgConfig& c, uint64_t seed)
      : learner_(observation_size, action_size, c, seed) {
    switch (c.regularizer) {
      case DdpgConfig::Regularizer::kNone:
        name_ = "ddpg";
        break;
      case DdpgConfig::Regularizer::kSgld:
        name_ = "sa_ddpg_sgld";
        break;
      case DdpgConfig::Regularizer::kConvex:
        name_ = "sa_ddpg_convex";
        break;
    }
    settings_.batch_size = c.batch_size;
    settings_.updates_per_step = c.updates_per_step;
    settings_.warmup_steps = c.warmup_steps;
    settings_.replay_capacity = c.replay_capacity;
    settings_.total_steps = c.total_steps;
    settings_.rate_slack = c.rate_slack;
    settings_.publish_every = c.publish_every;
    settings_.bootstrap_truncated = c.bootstrap_truncated;
    settings_.exploration = {c.ou_theta, c.ou_sigma, c.ou_dt, 0.0};
    settings_.eval_every = c.eval_every;
    settings_.eval_episodes = c.eval_episodes;
    settings_.best_from_steps =
        c.regularizer == DdpgConfig::Regularizer::kNone ? 0 : c.eps_start_steps + c.eps_ramp_steps;
  }
  const std::string& name() const override { return name_; }
  const OffPolicySettings& settings() const override { return settings_; }
  OffPolicyStats update(const TransitionBatch& batch, int64_t env_steps) override {
    const DdpgStats s = learner_.update(batch, env_steps);
    return {s.actor_loss,  s.critic_loss, s.q_mean,
            s.regularizer, s.robust_eps,  s.regularizer_seconds};
  }
  PolicySnapshot snapshot() const override {
    PolicySnapshot s;
    s.algorithm = name_;
    s.policy.network = learner_.actor();
    s.policy.eps_scale = learner_.config().state_std;
    s.policy.action_scale = learner_.config().action_std;
    s.value = learner_.critic();
    s.exploration = settings_.exploration;
    return s;
  }
  std::vector<std::pair<std::string, const nn::Network*>> networks() const override {
    return {{"policy", &learner_.actor()},
            {"value", &learner_.critic()},
            {"target_policy", &learner_.target_actor()},
            {"target_value", &learner_.target_critic()}};
  }
  void restore(const std::map<std::string, nn::Network>& n) override {
    for (const char* key : {"policy", "value", "target_policy", "target_value"}) {
      if (n.count(key) == 0)
        throw InputError(std::string("ddpg checkpoint: no ") + key + " network");
    }
    learner_.restore(n.at("policy"), n.at("value"), n.at("target_policy"), n.at("target_value"));
  }
  std::vector<std::pair<std::string, nn::Adam*>> optimizers() override {
    const auto o = learner_.optimizers();
    return {{"policy", o[0]}, {"value", o[1]}};
  }

 private:
  DdpgLearner learner_;
  std::string name_;
  OffPolicySettings settings_;
};

}  // namespace

bool is_off_policy_family(const std::string& family) {
  return family == "ddpg" || family == "sa_ddpg";
}

std::unique_ptr<OffPolicyAlgorithm> make_off_policy_algorithm(const std::string& family,
                                                              const ConfigNode* config,
                                                              int observation_size, int action_size,
                                                              uint64_t seed) {
  if (!is_off_policy_family(family))
    throw InputError("algorithm: expected ddpg or sa_ddpg for an off-policy learner, got '" +
                     family + "'");
  const DdpgConfig c = config != nullptr ? DdpgConfig::from_config(*config) : DdpgConfig{};
  const std::string where = config != nullptr ? config->file() + ": " : std::string();
  if (family == "ddpg" && c.regularizer != DdpgConfig::Regularizer::kNone)
    throw InputError(where + "regularizer: algorithm ddpg trains without one; use sa_ddpg");
  if (family == "sa_ddpg" && c.regularizer == DdpgConfig::Regularizer::kNone)
    throw InputError(where + "regularizer: algorithm sa_ddpg needs sgld or convex");
  try {
    c.check_sizes(observation_size, action_size);
  } catch (const InputError& e) {
    throw InputError(where + e.what());
  }
  return std::make_unique<DdpgAlgorithm>(observation_size, action_size, c, seed);
}

void add_transitions(ReplayBuffer& buffer, const StepChunk& chunk, bool bootstrap_truncated) {
  const Eigen::Index rows = chunk.raw_observations.rows();
  if (chunk.next_raw_observations.rows() != rows ||
      chunk.next_raw_observations.cols() != chunk.raw_observations.cols()) {
    throw InputError("next_observations: an off-policy chunk needs one per step");
  }
  if (chunk.raw_observations.cols() != buffer.observation_size() ||
      chunk.actions.cols() != buffer.action_size()) {
    throw InputError("the chunk's observation or action size does not match the replay buffer");
  }
  for (Eigen::Index r = 0; r < rows; ++r) {
    const auto i = static_cast<size_t>(r);
    const bool done = chunk.terminated[i] || (chunk.truncated[i] && !bootstrap_truncated);
    buffer.add(chunk.raw_observations.row(r).data(), chunk.actions.row(r).data(),
               chunk.rewards(r, 0), chunk.next_raw_observations.row(r).data(), done);
  }
}

std::vector<double> evaluate_actor(const std::string& env_name, const nn::Network& actor,
                                   int episodes, uint64_t seed) {
  envs::VectorEnv env(env_name, 1, seed, 1);
  DeterministicCollector collector(env);
  Rng unused(seed);
  std::vector<double> returns;
  while (static_cast<int>(returns.size()) < episodes) {
    const StepChunk c = collector.collect_steps(actor, nullptr, false, 256, unused);
    for (const envs::FinishedEpisode& e : c.finished) {
      if (static_cast<int>(returns.size()) < episodes) returns.push_back(e.episode_return);
    }
  }
  return returns;
}

DeterministicCollector::DeterministicCollector(envs::VectorEnv& env)
    : env_(env), low_(env.env(0).action_low()), high_(env.env(0).action_high()) {}

StepChunk DeterministicCollector::collect_steps(const nn::Network& actor, const OuOptions* noise,
                                                bool random_actions, int steps_per_env, Rng& rng,
                                                const Perturbation* perturb) {
  const int envs = env_.size(), act = env_.action_size(), obs = env_.observation_size();
  if (actor.input_size() != obs || actor.output_size() != act)
    throw std::invalid_argument("DeterministicCollector: the actor does not fit the env");
  if (!started_) {
    observation_ = env_.reset().cast<float>();
    started_ = true;
  }
  if (noise != nullptr &&
      (noise_.empty() || noise->theta != noise_options_.theta ||
       noise->sigma != noise_options_.sigma || noise->dt != noise_options_.dt)) {
    noise_.assign(static_cast<size_t>(envs), OrnsteinUhlenbeck(act, *noise));
    noise_options_ = *noise;
  }
  const Eigen::Index rows = static_cast<Eigen::Index>(steps_per_env) * envs;
  StepChunk c;
  c.steps = steps_per_env;
  c.envs = envs;
  c.raw_observations.resize(rows, obs);
  c.observations.resize(rows, obs);
  c.next_raw_observations.resize(rows, obs);
  c.actions.resize(rows, act);
  c.log_probs = nn::Matrix::Zero(rows, 1);
  c.values = nn::Matrix::Zero(rows, 1);
  c.final_values = nn::Matrix::Zero(rows, 1);
  c.last_values = nn::Matrix::Zero(envs, 1);
  c.rewards.resize(rows, 1);
  c.terminated.assign(static_cast<size_t>(rows), 0);
  c.truncated.assign(static_cast<size_t>(rows), 0);
  c.perturbed.assign(static_cast<size_t>(rows), perturb != nullptr ? 1 : 0);
  for (int t = 0; t < steps_per_env; ++t) {
    const nn::Matrix seen = perturb != nullptr ? (*perturb)(observation_) : observation_;
    Eigen::MatrixXd actions(envs, act);
    if (random_actions) {
      for (int i = 0; i < envs; ++i)
        for (int j = 0; j < act; ++j) actions(i, j) = rng.uniform(low_(j), high_(j));
    } else {
      actions = actor.predict(seen).cast<double>();
      for (int i = 0; i < envs; ++i) {
        if (noise != nullptr) {
          const std::vector<double>& x = noise_[static_cast<size_t>(i)].sample(rng);
          for (int j = 0; j < act; ++j) actions(i, j) += x[static_cast<size_t>(j)];
        }
        for (int j = 0; j < act; ++j) actions(i, j) = std::clamp(actions(i, j), low_(j), high_(j));
      }
    }
    const envs::VectorStep s = env_.step(actions);
    c.raw_observations.middleRows(t * envs, envs) = observation_;
    c.observations.middleRows(t * envs, envs) = seen;
    c.actions.middleRows(t * envs, envs) = actions.cast<float>();
    c.next_raw_observations.middleRows(t * envs, envs) = s.observations.cast<float>();
    for (int i = 0; i < envs; ++i) {
      const Eigen::Index r = t * envs + i;
      c.rewards(r, 0) = static_cast<float>(s.rewards(i));
      c.terminated[r] = s.terminated[i];
      c.truncated[r] = s.truncated[i];
      if (s.terminated[i] || s.truncated[i]) {
        c.next_raw_observations.row(r) = s.final_observations.row(i).cast<float>();
        if (!noise_.empty()) noise_[static_cast<size_t>(i)].reset();
      }
    }
    observation_ = s.observations.cast<float>();
    c.finished.insert(c.finished.end(), s.finished.begin(), s.finished.end());
  }
  return c;
}

}  // namespace sa_rl::algorithms
