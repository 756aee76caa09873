#include "sa_rl/algorithms/collectors.h"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "sa_rl/algorithms/dqn.h"
#include "sa_rl/attacks/ball_search.h"
#include "sa_rl/common/error.h"
#include "sa_rl/nn/distributions.h"

namespace sa_rl::algorithms {

using nn::Matrix;

// ---- RolloutCollector (PPO's actors) -------------------------------------------------------

RolloutCollector::RolloutCollector(envs::VectorEnv& env, nn::ObservationFilter& filter,
                                   double reward_clip)
    : env_(env), filter_(filter), reward_clip_(reward_clip) {
  if (filter.size() != env.observation_size()) {
    throw std::invalid_argument("rollout: the filter's size differs from the observations'");
  }
}

void RolloutCollector::set_perturb_ratio(double ratio, uint64_t seed) {
  if (!(ratio > 0 && ratio <= 1))
    throw std::invalid_argument("rollout: the perturb ratio must be in (0, 1]");
  perturb_ratio_ = ratio;
  perturb_schedule_ = Rng(seed);
}

void record_simulator_states(const envs::VectorEnv& env, int t, StepChunk& c) {
  const int size = env.env(0).simulator_state_size();
  if (size == 0) return;
  if (t == 0) c.simulator_states.resize(static_cast<Eigen::Index>(c.steps) * c.envs, size);
  for (int i = 0; i < c.envs; ++i)
    c.simulator_states.row(static_cast<Eigen::Index>(t) * c.envs + i) =
        env.env(i).simulator_state().transpose();
}

StepChunk first_steps(StepChunk c, int steps) {
  const Eigen::Index envs = c.envs, rows = static_cast<Eigen::Index>(steps) * envs;
  if (steps <= 0 || steps >= c.steps || c.values.rows() != static_cast<Eigen::Index>(c.steps) * envs)
    throw std::invalid_argument("first_steps: " + std::to_string(steps) + " of a chunk of " +
                                std::to_string(c.steps) + " steps with its values");
  // Episodes end in step order: those that ended in the kept rows come first.
  long ended = 0;
  for (Eigen::Index r = 0; r < rows; ++r)
    ended += c.terminated[static_cast<size_t>(r)] || c.truncated[static_cast<size_t>(r)];
  if (static_cast<size_t>(ended) < c.finished.size()) c.finished.resize(static_cast<size_t>(ended));
  c.last_values = c.values.middleRows(rows, envs);
  auto keep = [rows](auto& m) {
    if (m.rows() > rows) m.conservativeResize(rows, m.cols());
  };
  keep(c.raw_observations);
  keep(c.observations);
  keep(c.actions);
  keep(c.log_probs);
  keep(c.values);
  keep(c.rewards);
  keep(c.final_values);
  keep(c.next_raw_observations);
  keep(c.simulator_states);
  for (auto* flags : {&c.terminated, &c.truncated, &c.perturbed})
    if (flags->size() > static_cast<size_t>(rows)) flags->resize(static_cast<size_t>(rows));
  c.steps = steps;
  return c;
}

namespace {

// A feed-forward Gaussian policy and value: nothing carried between steps.
struct FeedForwardActing {
  const GaussianPolicy& policy;
  const nn::Network& value;
  bool deterministic;
  void begin_chunk(StepChunk&) {}
  Matrix act(const Matrix& seen, Rng& rng, Matrix* log_prob) {
    return deterministic ? policy.mode(seen, log_prob) : policy.sample(seen, rng, log_prob);
  }
  Matrix value_of(const Matrix& observation) { return value.predict(observation); }
  // V of an observation that is not stepped in: a time-limited episode's last, the next step's.
  Matrix peek_value(const Matrix& observation) const { return value.predict(observation); }
  void episode_ended(int) {}
};

// A recurrent policy and value over the collector's LSTM states (sized on first use).
struct RecurrentActing {
  const RecurrentGaussianPolicy& policy;
  const nn::RecurrentNetwork& value;
  bool deterministic;
  nn::LstmState<float>& policy_state;
  nn::LstmState<float>& value_state;
  void begin_chunk(StepChunk& c) {
    const auto fit = [&](nn::LstmState<float>& s, int hidden) {
      if (s.h.rows() != c.envs || s.h.cols() != hidden) s = nn::LstmState<float>::zeros(c.envs, hidden);
    };
    fit(policy_state, policy.mean.hidden_size());
    fit(value_state, value.hidden_size());
    c.policy_h = policy_state.h;
    c.policy_c = policy_state.c;
    c.value_h = value_state.h;
    c.value_c = value_state.c;
  }
  Matrix act(const Matrix& seen, Rng& rng, Matrix* log_prob) {
    return policy.act(seen, policy_state, deterministic, rng, log_prob);
  }
  Matrix value_of(const Matrix& observation) { return value.predict_step(observation, value_state); }
  Matrix peek_value(const Matrix& observation) const {
    nn::LstmState<float> copy = value_state;
    return value.predict_step(observation, copy);
  }
  void episode_ended(int copy) {
    for (nn::LstmState<float>* s : {&policy_state, &value_state}) {
      s->h.row(copy).setZero();
      s->c.row(copy).setZero();
    }
  }
};

}  // namespace

StepChunk RolloutCollector::collect_steps(const GaussianPolicy& policy, const nn::Network& value,
                                          int steps_per_env, Rng& rng,
                                          const Perturbation* perturb) {
  FeedForwardActing acting{policy, value, deterministic_};
  return collect_with(acting, steps_per_env, rng, perturb);
}

StepChunk RolloutCollector::collect_steps(const RecurrentGaussianPolicy& policy,
                                          const nn::RecurrentNetwork& value, int steps_per_env,
                                          Rng& rng, const Perturbation* perturb) {
  if (policy.mean.input_size() != env_.observation_size() ||
      value.input_size() != env_.observation_size() || value.output_size() != 1)
    throw std::invalid_argument("rollout: the recurrent policy or value does not fit the env");
  RecurrentActing acting{policy, value, deterministic_, policy_state_, value_state_};
  return collect_with(acting, steps_per_env, rng, perturb);
}

template <class Acting>
StepChunk RolloutCollector::collect_with(Acting& acting, int steps_per_env, Rng& rng,
                                         const Perturbation* perturb) {
  const int envs = env_.size();
  if (!started_) {
    raw_observation_ = env_.reset().cast<float>();
    observation_ = raw_observation_;
    filter_.apply(observation_);
    started_ = true;
  }
  const Eigen::Index rows = static_cast<Eigen::Index>(steps_per_env) * envs;
  StepChunk c;
  c.steps = steps_per_env;
  c.envs = envs;
  c.raw_observations.resize(rows, env_.observation_size());
  c.observations.resize(rows, env_.observation_size());
  c.actions.resize(rows, env_.action_size());
  c.log_probs.resize(rows, 1);
  c.values.resize(rows, 1);
  c.rewards.resize(rows, 1);
  c.final_values = Matrix::Zero(rows, 1);
  c.terminated.assign(static_cast<size_t>(rows), 0);
  c.truncated.assign(static_cast<size_t>(rows), 0);
  c.perturbed.assign(static_cast<size_t>(rows), perturb != nullptr ? 1 : 0);
  acting.begin_chunk(c);
  for (int t = 0; t < steps_per_env; ++t) {
    if (record_simulator_states_) record_simulator_states(env_, t, c);
    const bool attacked = perturb != nullptr &&
                          (perturb_ratio_ >= 1.0 || perturb_schedule_.uniform() < perturb_ratio_);
    const Matrix seen = attacked ? (*perturb)(observation_) : observation_;
    if (perturb != nullptr && !attacked)
      std::fill_n(c.perturbed.begin() + static_cast<long>(t) * envs, envs, uint8_t{0});
    Matrix log_prob;
    const Matrix actions = acting.act(seen, rng, &log_prob);
    // The value of the true state: the critic is not what the adversary attacks.
    const Matrix v = acting.value_of(observation_);
    const envs::VectorStep s = env_.step(actions.cast<double>());
    c.raw_observations.middleRows(t * envs, envs) = raw_observation_;
    c.observations.middleRows(t * envs, envs) = seen;
    c.actions.middleRows(t * envs, envs) = actions;
    c.log_probs.middleRows(t * envs, envs) = log_prob;
    c.values.middleRows(t * envs, envs) = v;
    bool any_truncated = false;
    for (int i = 0; i < envs; ++i) {
      const Eigen::Index r = t * envs + i;
      c.rewards(r, 0) = static_cast<float>(s.rewards(i));
      c.terminated[r] = s.terminated[i];
      c.truncated[r] = s.truncated[i];
      any_truncated = any_truncated || (s.truncated[i] && !s.terminated[i]);
    }
    if (any_truncated) {
      // Bootstrap a time-limited episode from its last observation, normalized without
      // updating the statistics (it is not a state the policy acts in).
      const Matrix vf = acting.peek_value(filter_.normalize(s.final_observations.cast<float>()));
      for (int i = 0; i < envs; ++i) c.final_values(t * envs + i, 0) = vf(i, 0);
    }
    for (int i = 0; i < envs; ++i)
      if (s.terminated[i] || s.truncated[i]) acting.episode_ended(i);
    raw_observation_ = s.observations.cast<float>();
    observation_ = raw_observation_;
    filter_.apply(observation_);
    c.finished.insert(c.finished.end(), s.finished.begin(), s.finished.end());
  }
  c.last_values = acting.peek_value(observation_);
  return c;
}

void RolloutCollector::replace_observations(const nn::Matrix& raw) {
  if (!started_) return;
  if (raw.rows() != raw_observation_.rows() || raw.cols() != raw_observation_.cols())
    throw std::invalid_argument("rollout: replacement observations of the wrong shape");
  raw_observation_ = raw;
  renormalize();
}

void RolloutCollector::renormalize() {
  if (started_) observation_ = filter_.normalize(raw_observation_);
}

PpoBatch RolloutCollector::collect(const GaussianPolicy& policy, const nn::Network& value,
                                   int steps_per_env, double gamma, double lambda, Rng& rng,
                                   std::vector<envs::FinishedEpisode>* finished) {
  const StepChunk c = collect_steps(policy, value, steps_per_env, rng);
  if (finished != nullptr) finished->insert(finished->end(), c.finished.begin(), c.finished.end());
  return make_ppo_batch({&c}, gamma, lambda, reward_clip_);
}

// ---- DeterministicCollector (DDPG's and DQN's actors) and the learner's evaluations ---------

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
          const attacks::SgldOptions pgd = attacks::SgldOptions::pgd(adv_steps_);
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
