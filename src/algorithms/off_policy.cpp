#include "sa_rl/algorithms/off_policy.h"

#include <algorithm>

#include "sa_rl/attacks/ball_search.h"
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
  OffPolicyStats update(const TransitionBatch& batch, const nn::Matrix&,
                        int64_t env_steps) override {
    const DdpgStats s = learner_.update(batch, env_steps);
    return {s.actor_loss, s.critic_loss,         s.q_mean, s.regularizer,
            s.robust_eps, s.regularizer_seconds, {}};
  }
  PolicySnapshot snapshot(int64_t) const override {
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
  void restore(const std::map<std::string, nn::Network>& n, int64_t) override {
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
  Rng& rng() override { return learner_.rng(); }

 private:
  DdpgLearner learner_;
  std::string name_;
  OffPolicySettings settings_;
};

class DqnAlgorithm : public OffPolicyAlgorithm {
 public:
  DqnAlgorithm(const OffPolicyTask& task, const DqnConfig& c, uint64_t seed)
      : learner_(task.image, task.observation_size, task.num_actions, c, seed) {
    switch (c.regularizer) {
      case DqnConfig::Regularizer::kNone:
        name_ = c.adv_train_ratio > 0 ? "adv_dqn" : "dqn";
        break;
      case DqnConfig::Regularizer::kConvex:
        name_ = "sa_dqn_convex";
        break;
      case DqnConfig::Regularizer::kPgd:
        name_ = "sa_dqn_pgd";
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
    settings_.discrete = true;
    settings_.prioritized = c.prioritized;
    settings_.per_alpha = c.per_alpha;
    settings_.eval_every = c.eval_every;
    settings_.eval_episodes = c.eval_episodes;
    // The reference selects models once the bound's beta is 0 (robust runs) or after 80% of
    // training (vanilla).
    settings_.best_from_steps = c.regularizer != DqnConfig::Regularizer::kNone
                                    ? c.eps_start_steps + c.eps_ramp_steps
                                    : static_cast<int64_t>(0.8 * c.total_steps);
  }
  const std::string& name() const override { return name_; }
  const OffPolicySettings& settings() const override { return settings_; }
  OffPolicyStats update(const TransitionBatch& batch, const nn::Matrix& weights,
                        int64_t env_steps) override {
    DqnStats s = learner_.update(batch, weights, env_steps);
    return {0.0,
            s.td_loss,
            s.q_mean,
            s.regularizer,
            s.robust_eps,
            s.regularizer_seconds,
            std::move(s.priorities)};
  }
  double per_beta(int64_t env_steps) const override { return learner_.config().beta_at(env_steps); }
  PolicySnapshot snapshot(int64_t env_steps) const override {
    const DqnConfig& c = learner_.config();
    PolicySnapshot s;
    s.algorithm = name_;
    s.policy.network = learner_.q();
    s.epsilon = c.epsilon_at(env_steps);
    if (c.adv_train_ratio > 0) {
      s.adv_ratio = c.adv_train_ratio;
      s.adv_eps = c.eps_at(env_steps);
      s.adv_steps = c.adv_train_steps;
    }
    return s;
  }
  std::vector<std::pair<std::string, const nn::Network*>> networks() const override {
    return {{"policy", &learner_.q()}, {"target_policy", &learner_.target_q()}};
  }
  void restore(const std::map<std::string, nn::Network>& n, int64_t updates) override {
    for (const char* key : {"policy", "target_policy"}) {
      if (n.count(key) == 0)
        throw InputError(std::string("dqn checkpoint: no ") + key + " network");
    }
    learner_.restore(n.at("policy"), n.at("target_policy"), updates);
  }
  std::vector<std::pair<std::string, nn::Adam*>> optimizers() override {
    return {{"policy", &learner_.optimizer()}};
  }
  Rng& rng() override { return learner_.rng(); }

 private:
  DqnLearner learner_;
  std::string name_;
  OffPolicySettings settings_;
};

}  // namespace

OffPolicyTask OffPolicyTask::of(const envs::Env& env) {
  return {env.observation_size(), env.action_size(), env.num_actions(), env.observation_shape()};
}

bool is_off_policy_family(const std::string& family) {
  return family == "ddpg" || family == "sa_ddpg" || family == "dqn" || family == "sa_dqn";
}

std::unique_ptr<OffPolicyAlgorithm> make_off_policy_algorithm(const std::string& family,
                                                              const ConfigNode* config,
                                                              int observation_size, int action_size,
                                                              uint64_t seed) {
  return make_off_policy_algorithm(family, config,
                                   OffPolicyTask{observation_size, action_size, 0, {}}, seed);
}

std::unique_ptr<OffPolicyAlgorithm> make_off_policy_algorithm(const std::string& family,
                                                              const ConfigNode* config,
                                                              const OffPolicyTask& task,
                                                              uint64_t seed) {
  if (!is_off_policy_family(family))
    throw InputError(
        "algorithm: expected ddpg, sa_ddpg, dqn or sa_dqn for an off-policy learner, got '" +
        family + "'");
  const std::string where = config != nullptr ? config->file() + ": " : std::string();
  const bool discrete_family = family == "dqn" || family == "sa_dqn";
  if (discrete_family != (task.num_actions > 0)) {
    throw InputError("algorithm: " + family + " needs a task with " +
                     (discrete_family ? "discrete actions (e.g. MinAtar/*)"
                                      : "continuous actions (e.g. the MuJoCo tasks)"));
  }
  if (discrete_family) {
    const DqnConfig c = config != nullptr ? DqnConfig::from_config(*config) : DqnConfig{};
    if (family == "dqn" && c.regularizer != DqnConfig::Regularizer::kNone)
      throw InputError(where + "regularizer: algorithm dqn trains without one; use sa_dqn");
    if (family == "sa_dqn" && c.regularizer == DqnConfig::Regularizer::kNone)
      throw InputError(where + "regularizer: algorithm sa_dqn needs convex or pgd");
    return std::make_unique<DqnAlgorithm>(task, c, seed);
  }
  const int observation_size = task.observation_size, action_size = task.action_size;
  const DdpgConfig c = config != nullptr ? DdpgConfig::from_config(*config) : DdpgConfig{};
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

void add_transitions(ReplayBuffer& buffer, const StepChunk& chunk, bool bootstrap_truncated,
                     PrioritizedSampler* sampler) {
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
    const int64_t slot =
        buffer.add(chunk.raw_observations.row(r).data(), chunk.actions.row(r).data(),
                   chunk.rewards(r, 0), chunk.next_raw_observations.row(r).data(), done);
    if (sampler != nullptr) sampler->on_insert(slot);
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
    : env_(env),
      num_actions_(env.env(0).num_actions()),
      low_(env.env(0).action_low()),
      high_(env.env(0).action_high()) {}

void DeterministicCollector::set_adversarial_behaviour(double ratio, double eps, int steps) {
  if (!(ratio >= 0 && ratio <= 1) || !(eps >= 0) || steps < 1)
    throw std::invalid_argument("set_adversarial_behaviour: bad ratio, eps or steps");
  adv_ratio_ = ratio;
  adv_eps_ = eps;
  adv_steps_ = steps;
}

StepChunk DeterministicCollector::collect_steps(const nn::Network& actor, const OuOptions* noise,
                                                bool random_actions, int steps_per_env, Rng& rng,
                                                const Perturbation* perturb, double epsilon) {
  const int envs = env_.size(), act = env_.action_size(), obs = env_.observation_size();
  const int outputs = num_actions_ > 0 ? num_actions_ : act;
  if (actor.input_size() != obs || actor.output_size() != outputs)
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
    if (record_simulator_states_) record_simulator_states(env_, t, c);
    const nn::Matrix seen = perturb != nullptr ? (*perturb)(observation_) : observation_;
    Eigen::MatrixXd actions(envs, act);
    if (num_actions_ > 0) {
      nn::Matrix view = seen;
      if (adv_ratio_ > 0 && adv_eps_ > 0 && !random_actions) {
        // The baseline acts on PGD-perturbed observations for a fraction of the copies.
        std::vector<Eigen::Index> rows;
        for (int i = 0; i < envs; ++i) {
          if (rng.uniform() < adv_ratio_) rows.push_back(i);
        }
        if (!rows.empty()) {
          nn::Matrix sub(static_cast<Eigen::Index>(rows.size()), obs);
          for (size_t k = 0; k < rows.size(); ++k) sub.row(k) = seen.row(rows[k]);
          attacks::SgldOptions pgd;
          pgd.steps = adv_steps_;
          pgd.beta = 0;
          pgd.start = attacks::SgldOptions::Start::kUniformBall;
          const nn::Matrix moved = attacks::maximize_in_ball(
              sub, adv_eps_, attacks::q_cross_entropy(actor, greedy_actions(actor, sub)), pgd, rng,
              std::make_pair(0.0f, 1.0f));
          for (size_t k = 0; k < rows.size(); ++k) view.row(rows[k]) = moved.row(k);
        }
      }
      const std::vector<int> greedy =
          random_actions ? std::vector<int>() : greedy_actions(actor, view);
      for (int i = 0; i < envs; ++i) {
        const bool explore = random_actions || (epsilon > 0 && rng.uniform() < epsilon);
        actions(i, 0) = explore ? static_cast<double>(rng.uniform_int(num_actions_)) : greedy[i];
      }
    } else if (random_actions) {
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
