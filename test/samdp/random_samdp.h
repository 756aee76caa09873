#pragma once

#include "sa_rl/common/rng.h"
#include "sa_rl/samdp/samdp.h"

namespace sa_rl::test {

// A random SA-MDP: each (s, a) reaches up to 3 successors; B(s) contains s and a random subset.
inline samdp::Samdp random_samdp(Rng& rng, int states, int actions, double gamma) {
  samdp::Samdp m;
  m.mdp.gamma = gamma;
  m.mdp.num_states = states;
  m.mdp.num_actions = actions;
  m.mdp.outcomes.resize(static_cast<size_t>(states * actions));
  for (int s = 0; s < states; ++s) {
    m.state_names.push_back("s" + std::to_string(s));
    for (int a = 0; a < actions; ++a) {
      const int k = 1 + static_cast<int>(rng.uniform_int(3));
      std::vector<double> w;
      double total = 0;
      for (int i = 0; i < k; ++i) total += w.emplace_back(rng.uniform(0.1, 1.0));
      std::vector<int> used;
      for (int i = 0; i < k; ++i) {
        int next = static_cast<int>(rng.uniform_int(states));
        bool dup = false;
        for (auto& o : m.mdp.at(s, a)) {
          if (o.next == next) {
            o.probability += w[i] / total;
            dup = true;
          }
        }
        if (!dup) m.mdp.at(s, a).push_back({next, w[i] / total, rng.uniform(-1.0, 2.0)});
      }
    }
    m.perturbation.push_back({s});
    for (int t = 0; t < states; ++t) {
      if (t != s && rng.uniform() < 0.4) m.perturbation.back().push_back(t);
    }
  }
  for (int a = 0; a < actions; ++a) m.action_names.push_back("a" + std::to_string(a));
  return m;
}

inline samdp::Policy random_policy(Rng& rng, int states, int actions) {
  samdp::Policy p(states, actions);
  for (int s = 0; s < states; ++s) {
    for (int a = 0; a < actions; ++a) p(s, a) = rng.uniform(0.01, 1.0);
    p.row(s) /= p.row(s).sum();
  }
  return p;
}

}  // namespace sa_rl::test
