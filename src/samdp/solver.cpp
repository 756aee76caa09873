#include "sa_rl/samdp/solver.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace sa_rl::samdp {
namespace {

// sum_a pi(a|shown) sum_s' p(s'|s,a) [R(s,a,s') + gamma V(s')]: the agent is in s but acts on
// the observation `shown`.
double backup(const FiniteMdp& mdp, const Policy& policy, int s, int shown,
              const Eigen::VectorXd& v) {
  double total = 0;
  for (int a = 0; a < mdp.num_actions; ++a) {
    const double pa = policy(shown, a);
    if (pa == 0) continue;
    double q = 0;
    for (const Outcome& o : mdp.at(s, a)) q += o.probability * (o.reward + mdp.gamma * v(o.next));
    total += pa * q;
  }
  return total;
}

double action_value(const FiniteMdp& mdp, int s, int a, const Eigen::VectorXd& v) {
  double q = 0;
  for (const Outcome& o : mdp.at(s, a)) q += o.probability * (o.reward + mdp.gamma * v(o.next));
  return q;
}

// The sweep stops when the largest change is below the threshold, or below what rounding of
// values of this magnitude can resolve (so huge rewards cannot make it spin forever).
bool converged(double delta, const Eigen::VectorXd& v, double threshold) {
  const double scale = v.size() > 0 ? v.cwiseAbs().maxCoeff() : 0.0;
  return delta < std::max(threshold, 64 * std::numeric_limits<double>::epsilon() * scale);
}

void check_inputs(const FiniteMdp& mdp, const Policy& policy) {
  if (policy.rows() != mdp.num_states || policy.cols() != mdp.num_actions) {
    throw std::invalid_argument("samdp: policy shape does not match the MDP");
  }
  if (!(mdp.gamma >= 0 && mdp.gamma < 1)) throw std::invalid_argument("samdp: gamma not in [0, 1)");
}

}  // namespace

Evaluation evaluate_policy(const FiniteMdp& mdp, const Policy& policy, double threshold) {
  check_inputs(mdp, policy);
  Evaluation out;
  out.value = Eigen::VectorXd::Zero(mdp.num_states);
  double delta;
  do {
    delta = 0;
    for (int s = 0; s < mdp.num_states; ++s) {
      const double v = backup(mdp, policy, s, s, out.value);
      delta = std::max(delta, std::abs(v - out.value(s)));
      out.value(s) = v;
    }
    ++out.sweeps;
  } while (!converged(delta, out.value, threshold));
  return out;
}

AdversarialEvaluation evaluate_under_optimal_adversary(const Samdp& samdp, const Policy& policy,
                                                       double threshold) {
  const FiniteMdp& mdp = samdp.mdp;
  check_inputs(mdp, policy);
  AdversarialEvaluation out;
  out.value = Eigen::VectorXd::Zero(mdp.num_states);
  out.adversary.assign(static_cast<size_t>(mdp.num_states), 0);
  double delta;
  do {
    delta = 0;
    for (int s = 0; s < mdp.num_states; ++s) {
      double best = std::numeric_limits<double>::infinity();
      for (int shown : samdp.perturbation[s]) {
        best = std::min(best, backup(mdp, policy, s, shown, out.value));
      }
      delta = std::max(delta, std::abs(best - out.value(s)));
      out.value(s) = best;
    }
    ++out.sweeps;
  } while (!converged(delta, out.value, threshold));
  // nu*(s): the first perturbation attaining the minimum against the converged values; values
  // within a relative 1e-9 count as ties (they differ only by the residual of the sweep).
  for (int s = 0; s < mdp.num_states; ++s) {
    const auto& ball = samdp.perturbation[s];
    out.adversary[s] = ball.front();
    double best = backup(mdp, policy, s, ball.front(), out.value);
    for (int shown : ball) {
      const double v = backup(mdp, policy, s, shown, out.value);
      if (v < best - 1e-9 * std::max(1.0, std::abs(best))) {
        best = v;
        out.adversary[s] = shown;
      }
    }
  }
  return out;
}

Eigen::VectorXd adversarial_bellman(const Samdp& samdp, const Policy& policy,
                                    const Eigen::VectorXd& value) {
  check_inputs(samdp.mdp, policy);
  Eigen::VectorXd out(samdp.mdp.num_states);
  for (int s = 0; s < samdp.mdp.num_states; ++s) {
    double best = std::numeric_limits<double>::infinity();
    for (int shown : samdp.perturbation[s]) {
      best = std::min(best, backup(samdp.mdp, policy, s, shown, value));
    }
    out(s) = best;
  }
  return out;
}

FiniteMdp adversary_mdp(const Samdp& samdp, const Policy& policy) {
  const FiniteMdp& mdp = samdp.mdp;
  check_inputs(mdp, policy);
  const int S = mdp.num_states;
  double r_min = std::numeric_limits<double>::infinity();
  double r_max = -std::numeric_limits<double>::infinity();
  for (const auto& row : mdp.outcomes) {
    for (const Outcome& o : row) {
      r_min = std::min(r_min, o.reward);
      r_max = std::max(r_max, o.reward);
    }
  }
  // Inside B(s) the adversary's reward lies in [-r_max, -r_min]; a constant below
  // (-r_max + gamma r_min) / (1 - gamma) makes any step outside B(s) worse than staying inside
  // forever (the condition on C in Lemma 1's proof).
  const double outside = (-r_max + mdp.gamma * r_min) / (1.0 - mdp.gamma) - 1.0;

  FiniteMdp out;
  out.gamma = mdp.gamma;
  out.num_states = S;
  out.num_actions = S;
  out.outcomes.assign(static_cast<size_t>(S * S), {});
  std::vector<double> p_hat(S), pr_hat(S);
  for (int s = 0; s < S; ++s) {
    const auto& ball = samdp.perturbation[s];
    for (int shown = 0; shown < S; ++shown) {
      std::fill(p_hat.begin(), p_hat.end(), 0.0);
      std::fill(pr_hat.begin(), pr_hat.end(), 0.0);
      for (int a = 0; a < mdp.num_actions; ++a) {
        const double pa = policy(shown, a);
        if (pa == 0) continue;
        for (const Outcome& o : mdp.at(s, a)) {
          p_hat[o.next] += pa * o.probability;
          pr_hat[o.next] += pa * o.probability * o.reward;
        }
      }
      const bool allowed = std::find(ball.begin(), ball.end(), shown) != ball.end();
      for (int next = 0; next < S; ++next) {
        if (p_hat[next] <= 0) continue;
        out.at(s, shown).push_back(
            {next, p_hat[next], allowed ? -pr_hat[next] / p_hat[next] : outside});
      }
    }
  }
  return out;
}

OptimalSolution solve_optimal(const FiniteMdp& mdp, double threshold) {
  if (!(mdp.gamma >= 0 && mdp.gamma < 1)) throw std::invalid_argument("samdp: gamma not in [0, 1)");
  OptimalSolution out;
  out.value = Eigen::VectorXd::Zero(mdp.num_states);
  double delta;
  do {
    delta = 0;
    for (int s = 0; s < mdp.num_states; ++s) {
      double best = -std::numeric_limits<double>::infinity();
      for (int a = 0; a < mdp.num_actions; ++a)
        best = std::max(best, action_value(mdp, s, a, out.value));
      delta = std::max(delta, std::abs(best - out.value(s)));
      out.value(s) = best;
    }
    ++out.sweeps;
  } while (!converged(delta, out.value, threshold));
  out.greedy.assign(static_cast<size_t>(mdp.num_states), 0);
  for (int s = 0; s < mdp.num_states; ++s) {
    double best = action_value(mdp, s, 0, out.value);
    for (int a = 1; a < mdp.num_actions; ++a) {
      const double q = action_value(mdp, s, a, out.value);
      if (q > best + 1e-9 * std::max(1.0, std::abs(best))) {
        best = q;
        out.greedy[s] = a;
      }
    }
  }
  return out;
}

Policy deterministic_policy(const std::vector<int>& actions, int num_actions) {
  Policy p = Policy::Zero(static_cast<Eigen::Index>(actions.size()), num_actions);
  for (size_t s = 0; s < actions.size(); ++s) p(static_cast<Eigen::Index>(s), actions[s]) = 1.0;
  return p;
}

double theorem5_bound(const Samdp& samdp, const Policy& policy) {
  const FiniteMdp& mdp = samdp.mdp;
  check_inputs(mdp, policy);
  double max_tv = 0;
  for (int s = 0; s < mdp.num_states; ++s) {
    for (int shown : samdp.perturbation[s]) {
      max_tv = std::max(max_tv, 0.5 * (policy.row(s) - policy.row(shown)).cwiseAbs().sum());
    }
  }
  const double g = mdp.gamma;
  const double alpha = 2.0 * (1.0 + g / ((1.0 - g) * (1.0 - g))) * mdp.max_abs_reward();
  return alpha * max_tv;
}

}  // namespace sa_rl::samdp
