#pragma once

// Exact solvers for finite SA-MDPs: policy evaluation with and without the optimal adversary
// (Algorithm 1), the adversary's own MDP of Lemma 1, and value iteration.

#include <vector>

#include "sa_rl/samdp/samdp.h"

namespace sa_rl::samdp {

struct Evaluation {
  Eigen::VectorXd value;
  int sweeps = 0;
};

struct AdversarialEvaluation {
  Eigen::VectorXd value;       // V-tilde under nu*
  std::vector<int> adversary;  // nu*(s), a state of B(s) (the first minimizer)
  int sweeps = 0;
};

struct OptimalSolution {
  Eigen::VectorXd value;
  std::vector<int> greedy;  // an optimal deterministic action per state
  int sweeps = 0;
};

// V^pi of the plain MDP, by in-place sweeps until the largest change is below `threshold`.
Evaluation evaluate_policy(const FiniteMdp& mdp, const Policy& policy, double threshold = 1e-10);

// Algorithm 1: V-tilde^{pi o nu*} by in-place sweeps of
//   V(s) <- min_{s_nu in B(s)} sum_a pi(a|s_nu) sum_s' p(s'|s,a) [R + gamma V(s')].
AdversarialEvaluation evaluate_under_optimal_adversary(const Samdp& samdp, const Policy& policy,
                                                       double threshold = 1e-10);

// One application of the operator L of Theorem 2 (not in place).
Eigen::VectorXd adversarial_bellman(const Samdp& samdp, const Policy& policy,
                                    const Eigen::VectorXd& value);

// Lemma 1: the MDP whose actions are the perturbed states and whose optimal policy is nu*.
// Its reward is the negated expected reward (and a large negative constant outside B(s)).
FiniteMdp adversary_mdp(const Samdp& samdp, const Policy& policy);

// Value iteration (max) on a plain MDP.
OptimalSolution solve_optimal(const FiniteMdp& mdp, double threshold = 1e-10);

// A deterministic policy as probabilities.
Policy deterministic_policy(const std::vector<int>& actions, int num_actions);

// Theorem 5's right-hand side: alpha * max_s max_{s' in B(s)} D_TV(pi(.|s), pi(.|s')),
// alpha = 2 [1 + gamma / (1 - gamma)^2] max |R|.
double theorem5_bound(const Samdp& samdp, const Policy& policy);

}  // namespace sa_rl::samdp
