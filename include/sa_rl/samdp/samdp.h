#pragma once

// Finite MDPs and state-adversarial MDPs (seed appendix A and B), loaded from YAML:
//
//   gamma: 0.99
//   states: [S1, S2, S3]
//   actions: [A1, A2]
//   transitions:            # one row per (s, a, s') with p > 0
//     - {s: S1, a: A1, next: S1, p: 1.0, r: 0.0}
//   perturbation:           # B(s): the states the adversary may show instead of s
//     S1: [S1, S2, S3]
//   policy:                 # optional: pi(a|s) per state, in `actions` order
//     S1: [0.0, 1.0]

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

namespace sa_rl::samdp {

struct Outcome {
  int next = 0;
  double probability = 0;
  double reward = 0;
};

struct FiniteMdp {
  double gamma = 0.99;
  int num_states = 0;
  int num_actions = 0;
  // outcomes[s * num_actions + a]: the successors of (s, a) with p > 0.
  std::vector<std::vector<Outcome>> outcomes;

  const std::vector<Outcome>& at(int s, int a) const { return outcomes[s * num_actions + a]; }
  std::vector<Outcome>& at(int s, int a) { return outcomes[s * num_actions + a]; }
  // max |R(s, a, s')| over the listed transitions.
  double max_abs_reward() const;
};

// pi(a|s): num_states x num_actions, rows sum to 1.
using Policy = Eigen::MatrixXd;

struct Samdp {
  FiniteMdp mdp;
  std::vector<std::string> state_names;
  std::vector<std::string> action_names;
  // perturbation[s]: B(s), the states the adversary may substitute for s (non-empty).
  std::vector<std::vector<int>> perturbation;
};

struct SamdpModel {
  Samdp samdp;
  std::optional<Policy> policy;
};

// Loaders throw InputError with "file: key: what was expected".
SamdpModel load_samdp(const std::string& path);
// A file with a top-level `policy:` map, checked against the model's states and actions.
Policy load_policy(const std::string& path, const Samdp& samdp);

// Checks that every row of `policy` is a distribution over the actions (within 1e-9).
void check_policy(const Policy& policy, const Samdp& samdp);

}  // namespace sa_rl::samdp
