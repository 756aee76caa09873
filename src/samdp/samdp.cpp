#include "sa_rl/samdp/samdp.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>

#include "sa_rl/common/config.h"
#include "sa_rl/common/error.h"

namespace sa_rl::samdp {
namespace {

constexpr double kSumTolerance = 1e-9;

std::string join(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

std::vector<std::string> read_names(const ConfigNode& node, const char* what) {
  const ConfigNode list = node.as_sequence();
  if (list.size() == 0) node.fail(std::string("expected a non-empty list of ") + what);
  std::vector<std::string> names;
  std::set<std::string> seen;
  for (size_t i = 0; i < list.size(); ++i) {
    std::string name = list[i].as_string();
    if (!seen.insert(name).second) list[i].fail("duplicate name '" + name + "'");
    names.push_back(std::move(name));
  }
  return names;
}

int index_of(const ConfigNode& node, const std::vector<std::string>& names, const char* what) {
  const std::string name = node.as_string();
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i] == name) return static_cast<int>(i);
  }
  node.fail(std::string("unknown ") + what + " '" + name + "' (" + what + "s: " + join(names) +
            ")");
}

// Every key of a per-state map must name a state.
void check_state_keys(const ConfigNode& map, const std::vector<std::string>& states) {
  for (const std::string& key : map.keys()) {
    if (std::find(states.begin(), states.end(), key) == states.end()) {
      map.fail("unknown state '" + key + "' (states: " + join(states) + ")");
    }
  }
}

Policy read_policy(const ConfigNode& node, const Samdp& samdp) {
  const ConfigNode map = node.as_map();
  const int S = samdp.mdp.num_states, A = samdp.mdp.num_actions;
  Policy policy(S, A);
  check_state_keys(map, samdp.state_names);
  for (int s = 0; s < S; ++s) {
    const ConfigNode row = map[samdp.state_names[s]].as_sequence();
    if (static_cast<int>(row.size()) != A) {
      row.fail("expected " + std::to_string(A) +
               " probabilities (one per action: " + join(samdp.action_names) + ")");
    }
    double total = 0;
    for (int a = 0; a < A; ++a) {
      const double p = row[a].as_double();
      if (p < 0 || p > 1) row[a].fail("expected a probability in [0, 1], got " + row[a].repr());
      policy(s, a) = p;
      total += p;
    }
    if (std::abs(total - 1.0) > kSumTolerance) {
      std::ostringstream msg;
      msg.precision(12);
      msg << "probabilities sum to " << total << ", expected 1 (within 1e-9)";
      row.fail(msg.str());
    }
  }
  return policy;
}

}  // namespace

double FiniteMdp::max_abs_reward() const {
  double m = 0;
  for (const auto& row : outcomes) {
    for (const Outcome& o : row) m = std::max(m, std::abs(o.reward));
  }
  return m;
}

void check_policy(const Policy& policy, const Samdp& samdp) {
  if (policy.rows() != samdp.mdp.num_states || policy.cols() != samdp.mdp.num_actions) {
    throw InputError("policy: expected " + std::to_string(samdp.mdp.num_states) + " x " +
                     std::to_string(samdp.mdp.num_actions) + " probabilities");
  }
  for (int s = 0; s < policy.rows(); ++s) {
    if ((policy.row(s).array() < 0).any() || std::abs(policy.row(s).sum() - 1.0) > kSumTolerance) {
      throw InputError("policy: row of state " + samdp.state_names[s] +
                       " is not a probability distribution");
    }
  }
}

SamdpModel load_samdp(const std::string& path) {
  const ConfigNode root = ConfigNode::load_file(path).as_map();
  SamdpModel model;
  Samdp& m = model.samdp;

  const ConfigNode gamma = root["gamma"];
  m.mdp.gamma = gamma.as_double();
  if (!(m.mdp.gamma >= 0.0 && m.mdp.gamma < 1.0)) {
    gamma.fail("expected a discount factor in [0, 1), got " + gamma.repr());
  }
  m.state_names = read_names(root["states"], "states");
  m.action_names = read_names(root["actions"], "actions");
  const int S = static_cast<int>(m.state_names.size());
  const int A = static_cast<int>(m.action_names.size());
  m.mdp.num_states = S;
  m.mdp.num_actions = A;
  m.mdp.outcomes.assign(static_cast<size_t>(S * A), {});

  const ConfigNode rows = root["transitions"].as_sequence();
  for (size_t i = 0; i < rows.size(); ++i) {
    const ConfigNode row = rows[i].as_map();
    const int s = index_of(row["s"], m.state_names, "state");
    const int a = index_of(row["a"], m.action_names, "action");
    const int next = index_of(row["next"], m.state_names, "state");
    const ConfigNode p = row["p"];
    const double prob = p.as_double();
    if (!(prob > 0.0 && prob <= 1.0)) p.fail("expected a probability in (0, 1], got " + p.repr());
    const double reward = row["r"].as_double();
    if (!std::isfinite(reward)) row["r"].fail("expected a finite reward");
    for (const Outcome& o : m.mdp.at(s, a)) {
      if (o.next == next) {
        row.fail("duplicate row for (" + m.state_names[s] + ", " + m.action_names[a] + ", " +
                 m.state_names[next] + ")");
      }
    }
    m.mdp.at(s, a).push_back({next, prob, reward});
  }
  for (int s = 0; s < S; ++s) {
    for (int a = 0; a < A; ++a) {
      double total = 0;
      for (const Outcome& o : m.mdp.at(s, a)) total += o.probability;
      if (std::abs(total - 1.0) > kSumTolerance) {
        std::ostringstream msg;
        msg.precision(12);
        msg << "probabilities of (" << m.state_names[s] << ", " << m.action_names[a] << ") sum to "
            << total << ", expected 1 (within 1e-9)";
        rows.fail(msg.str());
      }
    }
  }

  const ConfigNode perturbation = root["perturbation"].as_map();
  check_state_keys(perturbation, m.state_names);
  m.perturbation.resize(static_cast<size_t>(S));
  for (int s = 0; s < S; ++s) {
    const ConfigNode ball = perturbation[m.state_names[s]].as_sequence();
    if (ball.size() == 0) ball.fail("expected a non-empty list of states (B(s) may not be empty)");
    for (size_t i = 0; i < ball.size(); ++i) {
      const int t = index_of(ball[i], m.state_names, "state");
      if (std::find(m.perturbation[s].begin(), m.perturbation[s].end(), t) ==
          m.perturbation[s].end()) {
        m.perturbation[s].push_back(t);
      }
    }
  }

  if (root.has("policy")) model.policy = read_policy(root["policy"], m);
  return model;
}

Policy load_policy(const std::string& path, const Samdp& samdp) {
  const ConfigNode root = ConfigNode::load_file(path).as_map();
  return read_policy(root["policy"], samdp);
}

}  // namespace sa_rl::samdp
