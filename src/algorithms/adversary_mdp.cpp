#include "sa_rl/algorithms/adversary_mdp.h"

#include <cmath>
#include <optional>
#include <stdexcept>

#include "sa_rl/attacks/attack.h"
#include "sa_rl/attacks/ball_search.h"
#include "sa_rl/attacks/paad.h"
#include "sa_rl/common/error.h"

namespace sa_rl::algorithms {

namespace {

// What the victim's policy takes: normalized by its filter (PPO), raw without one (DDPG).
Eigen::VectorXd normalized(const std::optional<nn::ObservationFilter>& filter,
                           const Eigen::VectorXd& raw) {
  if (!filter) return raw.cast<float>().cast<double>();
  const nn::Matrix row = raw.transpose().cast<float>();
  return filter->normalize(row).row(0).transpose().cast<double>();
}

}  // namespace

const char* adversary_kind_name(AdversaryKind kind) {
  return kind == AdversaryKind::kPolicy ? "paad" : "sa_rl";
}

AdversaryKind parse_adversary_kind(const std::string& name, const std::string& where) {
  if (name == "sa_rl") return AdversaryKind::kState;
  if (name == "paad") return AdversaryKind::kPolicy;
  throw InputError(where + ": unknown adversary kind '" + name +
                   "' (expected sa_rl: a perturbation per state dimension, or paad: PA-AD's "
                   "director of directions in the victim's action space)");
}

AdversaryMdp::AdversaryMdp(std::unique_ptr<envs::Env> base,
                           std::shared_ptr<const PolicySnapshot> victim, double eps,
                           bool deterministic_victim, AdversaryKind kind)
    : base_(std::move(base)), eps_(eps), deterministic_(deterministic_victim), kind_(kind) {
  if (!base_) throw std::invalid_argument("AdversaryMdp: needs a task");
  if (!(eps > 0) || !std::isfinite(eps)) throw InputError("victim eps: expected a number > 0");
  name_ = base_->name();
  set_victim(std::move(victim));
}

void check_victim(const envs::Env& task, const PolicySnapshot& victim) {
  const nn::NetworkFile& p = victim.policy;
  if (task.num_actions() > 0) {
    // A discrete task: the victim is a Q network over its observations (DQN).
    if (!is_q_policy(victim) || p.network.input_size() != task.observation_size() ||
        p.network.output_size() != task.num_actions() || task.num_actions() < 2) {
      throw InputError("victim: expected a Q network (DQN) over " + task.name() + "'s " +
                       std::to_string(task.observation_size()) + " observations and " +
                       std::to_string(task.num_actions()) + " discrete actions");
    }
    attacks::check_ball_scale(p.eps_scale, task.observation_size());
    return;
  }
  const bool gaussian = !p.log_std.empty();
  if (is_q_policy(victim) || p.input_size() != task.observation_size() ||
      p.output_size() != task.action_size() || (is_recurrent(victim) && !gaussian) ||
      (gaussian &&
       (static_cast<int>(p.log_std.size()) != task.action_size() || !p.observation_filter))) {
    throw InputError(
        "victim: expected a Gaussian policy with its observation filter (PPO, or recurrent: "
        "ppo_lstm) or a deterministic actor (DDPG) over " +
        task.name() + "'s " + std::to_string(task.observation_size()) + " observations and " +
        std::to_string(task.action_size()) + " continuous actions");
  }
  attacks::check_ball_scale(p.eps_scale, task.observation_size());
}

int AdversaryMdp::action_size() const {
  if (kind_ == AdversaryKind::kState) return base_->observation_size();
  // PA-AD's Atari director: a direction along the simplex of the victim's discrete actions.
  return base_->num_actions() > 0 ? base_->num_actions() - 1 : base_->action_size();
}

void AdversaryMdp::set_victim(std::shared_ptr<const PolicySnapshot> victim) {
  if (!victim) throw std::invalid_argument("AdversaryMdp: needs a victim");
  check_victim(*base_, *victim);
  const nn::NetworkFile& p = victim->policy;
  victim_ = std::move(victim);
  if (p.recurrent) {
    recurrent_ = RecurrentGaussianPolicy{*p.recurrent, p.log_std};
    // An episode under way goes on from the state it had (a new version of the same network).
    if (victim_state_.h.cols() != p.recurrent->hidden_size())
      victim_state_ = nn::LstmState<float>::zeros(1, p.recurrent->hidden_size());
  } else {
    recurrent_.reset();
    policy_ = GaussianPolicy{p.network, p.log_std};
  }
  // An episode under way goes on in the new victim's normalization.
  if (raw_.size() > 0) state_ = normalized(victim_->policy.observation_filter, raw_);
}

// SA-RL's entries are squashed by hardtanh; PA-AD's directions are used as sampled (only their
// direction matters), so their box is wide.
Eigen::VectorXd AdversaryMdp::action_low() const {
  return Eigen::VectorXd::Constant(action_size(), kind_ == AdversaryKind::kState ? -1.0 : -1e6);
}

Eigen::VectorXd AdversaryMdp::action_high() const {
  return Eigen::VectorXd::Constant(action_size(), kind_ == AdversaryKind::kState ? 1.0 : 1e6);
}

Eigen::VectorXd AdversaryMdp::reset(uint64_t seed) {
  raw_ = base_->reset(seed);
  state_ = normalized(victim_->policy.observation_filter, raw_);
  if (recurrent_) victim_state_ = nn::LstmState<float>::zeros(1, recurrent_->mean.hidden_size());
  rng_ = Rng(seed).split(0x76696374696dULL);        // the victim's own action noise ("victim")
  actor_rng_ = Rng(seed).split(0x70616164ULL);      // PA-AD's actor's random starts ("paad")
  return state_;
}

envs::StepResult AdversaryMdp::step(const Eigen::VectorXd& action) {
  if (action.size() != action_size()) {
    throw std::invalid_argument(name_ + " adversary: its action has " +
                                std::to_string(action.size()) + " entries, expected " +
                                std::to_string(action_size()));
  }
  if (!action.allFinite())
    throw std::invalid_argument(name_ + " adversary: perturbation is not finite");
  if (state_.size() == 0) throw std::logic_error(name_ + " adversary: step() before reset()");
  const nn::Matrix s = state_.transpose().cast<float>();
  const nn::NetworkFile& p = victim_->policy;
  // The ball of the other attacks on this victim: scaled per dimension by its eps_scale (DDPG's
  // state std), within the filter's clip range (PPO's normalized observations).
  const bool q_victim = is_q_policy(*victim_);
  const nn::Matrix u = action.transpose().cast<float>();
  nn::Matrix seen =
      kind_ == AdversaryKind::kState
          ? attacks::squashed_perturbation(s, u, eps_, p.eps_scale)
          : (q_victim ? attacks::paad_q_perturb(p.network, s, u, eps_, p.eps_scale)
                      : attacks::paad_perturb(
                            recurrent_ ? attacks::ObservationMap(recurrent_->mean, victim_state_)
                                       : attacks::ObservationMap(p.network),
                            s, u, eps_, p.eps_scale, attacks::PaadActorOptions{}, actor_rng_));
  if (p.observation_filter) {
    const float clip = static_cast<float>(p.observation_filter->clip());
    seen = seen.cwiseMax(-clip).cwiseMin(clip);
  }
  // DQN's observations are cells in [0, 1]; its attacks (the adversary node's) clip there too.
  if (q_victim) seen = seen.cwiseMax(0.0f).cwiseMin(1.0f);
  seen_ = seen.row(0).transpose().cast<double>();
  Eigen::VectorXd a;
  if (q_victim) {  // greedy (at evaluation), or its epsilon-greedy behaviour when sampling
    const nn::Matrix values = p.network.predict(seen);
    Eigen::Index best = 0;
    values.row(0).maxCoeff(&best);
    if (!deterministic_ && rng_.uniform() < victim_->epsilon)
      best = static_cast<Eigen::Index>(rng_.uniform_int(static_cast<uint64_t>(values.cols())));
    a = Eigen::VectorXd::Constant(1, static_cast<double>(best));
  } else if (recurrent_) {  // its state advances by what it saw
    nn::Matrix m = recurrent_->act(seen, victim_state_, deterministic_, rng_);
    a = m.row(0).transpose().cast<double>();
  } else if (p.log_std.empty()) {  // DDPG's actor, clipped to the action box as its actors do
    a = p.network.predict(seen).row(0).transpose().cast<double>();
    a = a.cwiseMax(base_->action_low()).cwiseMin(base_->action_high());
  } else {
    const nn::Matrix m =
        deterministic_ ? policy_.mode(seen, nullptr) : policy_.sample(seen, rng_, nullptr);
    a = m.row(0).transpose().cast<double>();
  }
  envs::StepResult r = base_->step(a);
  raw_ = r.observation;
  state_ = normalized(victim_->policy.observation_filter, raw_);
  r.observation = state_;
  r.reward = -r.reward;
  r.terms = {};
  r.terms[0] = r.reward;
  return r;
}

FiniteAdversaryEnv::FiniteAdversaryEnv(samdp::Samdp samdp, samdp::Policy policy,
                                       int max_episode_steps, AdversaryKind kind)
    : samdp_(std::move(samdp)),
      policy_(std::move(policy)),
      max_steps_(max_episode_steps),
      kind_(kind) {
  samdp::check_policy(policy_, samdp_);
  if (max_steps_ < 1) throw InputError("max_episode_steps: expected an integer >= 1");
}

Eigen::VectorXd FiniteAdversaryEnv::action_low() const {
  return Eigen::VectorXd::Constant(action_size(), -1e9);
}

Eigen::VectorXd FiniteAdversaryEnv::action_high() const {
  return Eigen::VectorXd::Constant(action_size(), 1e9);
}

namespace {

Eigen::VectorXd one_hot(int s, int n) {
  Eigen::VectorXd v = Eigen::VectorXd::Zero(n);
  v(s) = 1;
  return v;
}

// An index drawn from the distribution `p` (entries >= 0 summing to 1).
template <typename Weights>
int draw(const Weights& p, int n, Rng& rng) {
  double u = rng.uniform();
  for (int i = 0; i < n - 1; ++i) {
    u -= p(i);
    if (u < 0) return i;
  }
  return n - 1;
}

}  // namespace

int FiniteAdversaryEnv::shown_state(int s, const Eigen::VectorXd& action) const {
  const std::vector<int>& ball = samdp_.perturbation[static_cast<size_t>(s)];
  auto score = [&](int j) {
    return kind_ == AdversaryKind::kState ? action(j) : policy_.row(j).dot(action);
  };
  int best = ball.front();
  for (const int j : ball)
    if (score(j) > score(best)) best = j;
  return best;
}

Eigen::VectorXd FiniteAdversaryEnv::reset(uint64_t seed) {
  rng_ = Rng(seed);
  state_ = static_cast<int>(rng_.uniform_int(static_cast<uint64_t>(samdp_.mdp.num_states)));
  steps_ = 0;
  return one_hot(state_, samdp_.mdp.num_states);
}

envs::StepResult FiniteAdversaryEnv::step(const Eigen::VectorXd& action) {
  if (action.size() != action_size() || !action.allFinite())
    throw std::invalid_argument(name_ + ": expected " + std::to_string(action_size()) +
                                " finite entries");
  if (state_ < 0) throw std::logic_error(name_ + ": step() after the episode ended; reset()");
  const int shown = shown_state(state_, action);
  const int a = draw(policy_.row(shown), samdp_.mdp.num_actions, rng_);
  const std::vector<samdp::Outcome>& outcomes = samdp_.mdp.at(state_, a);
  Eigen::VectorXd p(static_cast<Eigen::Index>(outcomes.size()));
  for (size_t i = 0; i < outcomes.size(); ++i)
    p(static_cast<Eigen::Index>(i)) = outcomes[i].probability;
  const samdp::Outcome& o =
      outcomes[static_cast<size_t>(draw(p, static_cast<int>(p.size()), rng_))];
  envs::StepResult r;
  r.reward = -o.reward;
  r.terms[0] = r.reward;
  ++steps_;
  r.terminated = rng_.uniform() >= samdp_.mdp.gamma;
  r.truncated = !r.terminated && steps_ >= max_steps_;
  state_ = r.terminated || r.truncated ? -1 : o.next;
  r.observation = one_hot(o.next, samdp_.mdp.num_states);
  return r;
}

std::shared_ptr<const PolicySnapshot> load_victim(const std::string& env,
                                                  const AdversaryTask& task) {
  const Checkpoint c = read_checkpoint(task.victim);
  if (!c.env.empty() && c.env != env)
    throw InputError("victim " + task.victim + " was trained on " + c.env + ", not " + env);
  auto victim = std::make_shared<PolicySnapshot>(c.policy);
  // Checked here rather than at the first copy: the message names the victim's files.
  if (!(task.eps > 0) || !std::isfinite(task.eps))
    throw InputError("victim eps: expected a number > 0");
  check_victim(*envs::make_env(env), *victim);
  return victim;
}

envs::EnvFactory task_factory(const std::string& env, const AdversaryTask& task) {
  if (task.victim.empty())
    return [env](const envs::EnvOptions& o) { return envs::make_env(env, o); };
  return adversary_factory(env, load_victim(env, task), task.eps, task.deterministic_victim,
                           task.kind);
}

envs::EnvFactory adversary_factory(const std::string& env,
                                   std::shared_ptr<const PolicySnapshot> victim, double eps,
                                   bool deterministic_victim, AdversaryKind kind) {
  return [env, victim, eps, deterministic_victim,
          kind](const envs::EnvOptions& o) -> std::unique_ptr<envs::Env> {
    return std::make_unique<AdversaryMdp>(envs::make_env(env, o), victim, eps,
                                          deterministic_victim, kind);
  };
}

}  // namespace sa_rl::algorithms
