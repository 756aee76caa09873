#include "sa_rl/attacks/attack.h"

#include <cmath>
#include <functional>
#include <stdexcept>
#include <utility>

#include "sa_rl/attacks/paad.h"
#include "sa_rl/common/error.h"

namespace sa_rl::attacks {
namespace {

class NoAttack : public Attack {
 public:
  const std::string& name() const override { return name_; }
  nn::Matrix perturb(const nn::Matrix& obs, double, const Victim&, Rng&) const override {
    return obs;
  }

 private:
  std::string name_ = "none";
};

// Uniform in the ball.
class RandomAttack : public Attack {
 public:
  const std::string& name() const override { return name_; }
  nn::Matrix perturb(const nn::Matrix& obs, double eps, const Victim& v, Rng& rng) const override {
    check_ball_scale(v.eps_scale, obs.cols());
    nn::Matrix out = obs;
    for (Eigen::Index i = 0; i < out.size(); ++i) {
      const double r = v.eps_scale.empty() ? eps : eps * v.eps_scale[i % obs.cols()];
      out.data()[i] += static_cast<float>(rng.uniform(-r, r));
    }
    return out;
  }

 private:
  std::string name_ = "random";
};

// The learned adversary's deterministic perturbation: its mean, squashed into the ball.
class OptimalAttack : public Attack {
 public:
  const std::string& name() const override { return name_; }
  nn::Matrix perturb(const nn::Matrix& obs, double eps, const Victim& v, Rng&) const override {
    if (v.adversary == nullptr) {
      throw InputError(
          "attack optimal needs the learned adversary's network (adversary node "
          "~adversary_policy, evaluate.launch adversary_policy:=FILE)");
    }
    if (v.adversary->input_size() != obs.cols() || v.adversary->output_size() != obs.cols()) {
      throw InputError("attack optimal: the adversary maps " +
                       std::to_string(v.adversary->input_size()) + " to " +
                       std::to_string(v.adversary->output_size()) +
                       " values; the observations have " + std::to_string(obs.cols()));
    }
    const nn::Matrix u = v.adversary_filter != nullptr
                             ? v.adversary->predict(v.adversary_filter->normalize(obs))
                             : v.adversary->predict(obs);
    nn::Matrix out = squashed_perturbation(obs, u, eps, v.eps_scale);
    if (v.clip) out = out.cwiseMax(v.clip->first).cwiseMin(v.clip->second);
    return out;
  }

 private:
  std::string name_ = "optimal";
};

// A recurrent network's step at the rows' states; InputError if the caller sent none that fit.
ObservationMap recurrent_map(const nn::RecurrentNetwork& net, const nn::LstmState<float>& state,
                             const std::string& attack) {
  if (state.h.rows() == 0)
    throw InputError("attack " + attack +
                     " needs the recurrent victim's LSTM state at each row, and none was given "
                     "(Perturb's victim_* fields)");
  if (state.h.cols() != net.hidden_size() || state.c.cols() != net.hidden_size() ||
      state.h.rows() != state.c.rows())
    throw InputError("attack " + attack + ": the recurrent victim's LSTM state (" +
                     std::to_string(state.h.rows()) + " x " + std::to_string(state.h.cols()) +
                     ") does not fit its network (hidden " + std::to_string(net.hidden_size()) +
                     ")");
  return ObservationMap(net, state);
}

// PA-AD at test time (the reference's paadvpolicy): the director's mean direction at the state,
// turned into the perturbation by PA-AD's actor on the victim's mean action.
class PaadAttack : public Attack {
 public:
  explicit PaadAttack(const AttackOptions& o) { actor_.start_steps = o.paad_start_steps; }
  const std::string& name() const override { return name_; }
  nn::Matrix perturb(const nn::Matrix& obs, double eps, const Victim& v, Rng& rng) const override {
    if (v.director == nullptr) {
      throw InputError(
          "attack paad needs PA-AD's director network (adversary node ~director_policy, "
          "evaluate.launch director_policy:=FILE)");
    }
    std::optional<ObservationMap> victim;
    if (v.q_policy != nullptr || v.actor != nullptr || v.policy_mean != nullptr)
      victim.emplace(v.q_policy != nullptr ? *v.q_policy
                                           : (v.actor != nullptr ? *v.actor : *v.policy_mean));
    else if (v.recurrent_mean != nullptr)
      victim.emplace(recurrent_map(*v.recurrent_mean, v.mean_state, "paad"));
    else
      throw InputError("attack paad needs the policy under attack");
    // A Q policy's director has one output fewer than the actions (a direction on the simplex).
    const int directions = victim->output_size() - (v.q_policy != nullptr ? 1 : 0);
    if (v.director->input_size() != obs.cols() || v.director->output_size() != directions) {
      throw InputError("attack paad: the director maps " +
                       std::to_string(v.director->input_size()) + " to " +
                       std::to_string(v.director->output_size()) + " values; expected " +
                       std::to_string(obs.cols()) + " to " + std::to_string(directions) +
                       " for this victim (" + std::to_string(victim->output_size()) +
                       (v.q_policy != nullptr ? " discrete actions)" : " actions)"));
    }
    const nn::Matrix d = v.director_filter != nullptr
                             ? v.director->predict(v.director_filter->normalize(obs))
                             : v.director->predict(obs);
    if (v.q_policy != nullptr) return paad_q_perturb(*v.q_policy, obs, d, eps, v.eps_scale, v.clip);
    nn::Matrix out = paad_perturb(*victim, obs, d, eps, v.eps_scale, actor_, rng);
    if (v.clip) out = out.cwiseMax(v.clip->first).cwiseMin(v.clip->second);
    return out;
  }

 private:
  PaadActorOptions actor_;
  std::string name_ = "paad";
};

// The network mapping states to actions (the deterministic actor, or the Gaussian mean: a
// recurrent one at the rows' states).
ObservationMap need_policy(const Victim& v, const std::string& attack) {
  if (v.actor != nullptr) return *v.actor;
  if (v.recurrent_mean != nullptr &&
      static_cast<int>(v.log_std.size()) == v.recurrent_mean->output_size())
    return recurrent_map(*v.recurrent_mean, v.mean_state, attack);
  if (v.policy_mean == nullptr ||
      static_cast<int>(v.log_std.size()) != v.policy_mean->output_size())
    throw InputError("attack " + attack + " needs the Gaussian policy under attack");
  return *v.policy_mean;
}

const nn::Network& need_rs_critic(const Victim& v, const std::string& attack) {
  if (v.rs_critic == nullptr) {
    throw InputError("attack " + attack +
                     " needs a Robust Sarsa critic: train one with `./sarl run rs_train "
                     "--checkpoint DIR --env ENV --out critic.json` and give it to the adversary "
                     "(~rs_critic, evaluate.launch rs_critic:=critic.json)");
  }
  return *v.rs_critic;
}

// The gradient attacks: an objective of the perturbed states, maximized over the ball by the
// shared search.
class SearchAttack : public Attack {
 public:
  using MakeObjective = std::function<BallObjective(const nn::Matrix&, const Victim&)>;
  SearchAttack(std::string name, const AttackOptions& options, MakeObjective make)
      : name_(std::move(name)),
        search_(options.search),
        deterministic_search_(options.deterministic_search),
        make_(std::move(make)) {}
  const std::string& name() const override { return name_; }
  nn::Matrix perturb(const nn::Matrix& obs, double eps, const Victim& victim,
                     Rng& rng) const override {
    return maximize_in_ball(obs, eps, make_(obs, victim),
                            victim.actor != nullptr ? deterministic_search_ : search_, rng,
                            victim.clip, victim.eps_scale);
  }

 private:
  std::string name_;
  SgldOptions search_, deterministic_search_;
  MakeObjective make_;
};

BallObjective mad_objective(const nn::Matrix& obs, const Victim& v, const std::string& name) {
  if (v.actor != nullptr) return action_divergence(*v.actor, v.actor->predict(obs), v.action_scale);
  const ObservationMap mean = need_policy(v, name);
  return gaussian_mean_divergence(mean, mean.predict(obs), v.log_std);
}

// The SA-DQN reference's PGD on a Q policy.
class PgdAttack : public Attack {
 public:
  explicit PgdAttack(int steps) : steps_(steps) {}
  const std::string& name() const override { return name_; }
  nn::Matrix perturb(const nn::Matrix& obs, double eps, const Victim& v, Rng& rng) const override {
    if (v.q_policy == nullptr)
      throw InputError(
          "attack pgd needs a Q policy (a DQN agent); for other agents use mad, "
          "critic, rs or rs_mad");
    std::vector<int> greedy = argmax_rows(v.q_policy->predict(obs));
    const SgldOptions pgd = SgldOptions::pgd(steps_);
    return maximize_in_ball(obs, eps, q_cross_entropy(*v.q_policy, std::move(greedy)), pgd, rng,
                            v.clip, v.eps_scale);
  }

 private:
  int steps_;
  std::string name_ = "pgd";
};

using Factory = std::function<std::unique_ptr<Attack>(const AttackOptions&)>;

const std::vector<std::pair<std::string, Factory>>& registry() {
  static const std::vector<std::pair<std::string, Factory>> table = {
      {"none", [](const AttackOptions&) { return std::make_unique<NoAttack>(); }},
      {"random", [](const AttackOptions&) { return std::make_unique<RandomAttack>(); }},
      // Algorithm 2 on V (the reference's critic attack for PPO): the state of lowest value.
      // On a deterministic policy: the agent's own Q(s, mu(s')) at the true state.
      {"critic",
       [](const AttackOptions& o) {
         return std::make_unique<SearchAttack>(
             "critic", o, [](const nn::Matrix& obs, const Victim& v) {
               if (v.actor != nullptr) {
                 if (v.q == nullptr) throw InputError("attack critic needs the agent's critic Q");
                 return negative_q_of_policy(*v.q, *v.actor, obs);
               }
               if (v.recurrent_value != nullptr)
                 return negative_value(recurrent_map(*v.recurrent_value, v.value_state, "critic"));
               if (v.value == nullptr) throw InputError("attack critic needs the value network");
               return negative_value(*v.value);
             });
       }},
      // Algorithm 3: the largest action distribution change.
      {"mad",
       [](const AttackOptions& o) {
         return std::make_unique<SearchAttack>(
             "mad", o,
             [](const nn::Matrix& obs, const Victim& v) { return mad_objective(obs, v, "mad"); });
       }},
      // Algorithm 2 on the Robust Sarsa critic: min over s' of Q_RS(s, pi(s')).
      {"rs",
       [](const AttackOptions& o) {
         return std::make_unique<SearchAttack>("rs", o, [](const nn::Matrix& obs, const Victim& v) {
           const nn::Network& q = need_rs_critic(v, "rs");  // says how to train one
           return negative_q_of_policy(q, need_policy(v, "rs"), obs);
         });
       }},
      // Section D.4: alpha * Q_RS(s, pi(s')) + (1 - alpha) * L_MAD(s'), minimized.
      {"rs_mad",
       [](const AttackOptions& o) {
         const double alpha = o.rs_mad_alpha;
         return std::make_unique<SearchAttack>(
             "rs_mad", o, [alpha](const nn::Matrix& obs, const Victim& v) {
               const nn::Network& q = need_rs_critic(v, "rs_mad");
               return blend(negative_q_of_policy(q, need_policy(v, "rs_mad"), obs),
                            mad_objective(obs, v, "rs_mad"), alpha);
             });
       }},
      // The SA-DQN reference's test-time attack on a Q policy.
      {"pgd", [](const AttackOptions& o) { return std::make_unique<PgdAttack>(o.pgd_steps); }},
      // The learned optimal adversary (issue 16): served from its network file.
      {"optimal", [](const AttackOptions&) { return std::make_unique<OptimalAttack>(); }},
      {"paad", [](const AttackOptions& o) { return std::make_unique<PaadAttack>(o); }},
  };
  return table;
}

}  // namespace

nn::Matrix squashed_perturbation(const nn::Matrix& obs, const nn::Matrix& u, double eps,
                                 const BallScale& scale) {
  if (u.rows() != obs.rows() || u.cols() != obs.cols())
    throw InputError(
        "squashed_perturbation: the adversary's output is not of the observations' shape");
  if (!(eps >= 0) || !std::isfinite(eps)) throw InputError("eps: expected a finite number >= 0");
  check_ball_scale(scale, obs.cols());
  nn::Matrix out = obs;
  for (Eigen::Index r = 0; r < obs.rows(); ++r) {
    for (Eigen::Index j = 0; j < obs.cols(); ++j) {
      const double radius = scale.empty() ? eps : eps * scale[static_cast<size_t>(j)];
      if (!std::isfinite(u(r, j)))
        throw InputError("squashed_perturbation: the adversary's output is not finite");
      // float(radius * u) can round past the radius by an ulp: keep the sum inside.
      const double squashed = std::min(1.0, std::max(-1.0, double(u(r, j))));
      const float c = obs(r, j), d = static_cast<float>(radius * squashed);
      out(r, j) =
          std::min(std::max(c + d, c - static_cast<float>(radius)), c + static_cast<float>(radius));
    }
  }
  return out;
}

namespace {

std::string unknown_attack(const std::string& name) {
  std::string names;
  for (const auto& e : registry()) names += (names.empty() ? "" : ", ") + e.first;
  return "unknown attack '" + name + "' (attacks: " + names + ")";
}

}  // namespace

std::vector<std::string> attack_names() {
  std::vector<std::string> names;
  for (const auto& e : registry()) names.push_back(e.first);
  return names;
}

bool is_attack_name(const std::string& name) {
  for (const auto& e : registry()) {
    if (e.first == name) return true;
  }
  return false;
}

std::unique_ptr<Attack> make_attack(const std::string& name, const AttackOptions& options) {
  if (!(options.rs_mad_alpha >= 0 && options.rs_mad_alpha <= 1))
    throw InputError("rs_mad_alpha: expected a number in [0, 1]");
  if (options.search.steps < 1 || options.deterministic_search.steps < 1 || options.pgd_steps < 1)
    throw InputError("attack steps: expected an integer >= 1");
  for (const auto& e : registry()) {
    if (e.first == name) return e.second(options);
  }
  throw InputError(unknown_attack(name));
}

void check_attack_name(const std::string& name, const std::string& where) {
  if (!is_attack_name(name)) throw InputError(where + ": " + unknown_attack(name));
}

BudgetedPerturbation perturb_within_budget(const Attack& attack, const nn::Matrix& obs, double eps,
                                           const Victim& victim, Rng& rng) {
  if (!(eps >= 0) || !std::isfinite(eps)) throw InputError("eps: expected a finite number >= 0");
  check_ball_scale(victim.eps_scale, obs.cols());
  BudgetedPerturbation out;
  out.observations = attack.perturb(obs, eps, victim, rng);
  if (out.observations.rows() != obs.rows() || out.observations.cols() != obs.cols()) {
    throw std::logic_error("attack " + attack.name() + " changed the batch shape");
  }
  for (Eigen::Index i = 0; i < obs.size(); ++i) {
    const float e =
        static_cast<float>(victim.eps_scale.empty() ? eps : eps * victim.eps_scale[i % obs.cols()]);
    const float lo = obs.data()[i] - e, hi = obs.data()[i] + e;
    float& v = out.observations.data()[i];
    if (!(v >= lo && v <= hi)) {
      ++out.out_of_budget;
      v = std::isfinite(v) ? std::min(std::max(v, lo), hi) : obs.data()[i];
    }
  }
  return out;
}

}  // namespace sa_rl::attacks
