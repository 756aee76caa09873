// samdp_solve: exact values of a finite SA-MDP under a fixed policy, with and without the
// optimal adversary, and the V-tilde grid of the appendix's Figures 6-8.

#include <cstdio>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "sa_rl/common/atomic_file.h"
#include "sa_rl/common/cli.h"
#include "sa_rl/common/error.h"
#include "sa_rl/samdp/samdp.h"
#include "sa_rl/samdp/solver.h"

using namespace sa_rl;
using namespace sa_rl::samdp;

namespace {

constexpr int kGridPoints = 101;
const double kGridP11[] = {0.0, 0.5, 1.0};

// V-tilde over (p11 in {0, .5, 1}) x (p21, p31 on a 101 x 101 grid); p_i1 = pi(first action|S_i).
std::string grid_csv(const Samdp& samdp, double threshold) {
  std::ostringstream csv;
  csv << "p11,p21,p31";
  for (const std::string& s : samdp.state_names) csv << "," << s;
  csv << "\n" << std::setprecision(10);
  Policy policy(3, 2);
  for (double p11 : kGridP11) {
    for (int i = 0; i < kGridPoints; ++i) {
      for (int j = 0; j < kGridPoints; ++j) {
        const double p21 = i / double(kGridPoints - 1), p31 = j / double(kGridPoints - 1);
        policy << p11, 1 - p11, p21, 1 - p21, p31, 1 - p31;
        const AdversarialEvaluation e = evaluate_under_optimal_adversary(samdp, policy, threshold);
        csv << p11 << "," << p21 << "," << p31;
        for (int s = 0; s < 3; ++s) csv << "," << e.value(s);
        csv << "\n";
      }
    }
  }
  return csv.str();
}

int run(int argc, char** argv) {
  CommandLine cli(
      "samdp_solve",
      "Evaluates a policy of a finite SA-MDP exactly: V in the MDP, V-tilde under the\n"
      "optimal adversary nu* (Algorithm 1), and nu* itself. Without a policy in the\n"
      "model or --policy, the MDP's optimal policy is evaluated.",
      {{"model", "M.yaml", "the SA-MDP (required)"},
       {"policy", "P.yaml", "a file with a `policy:` map (overrides the model's)"},
       {"json", "", "print one JSON object instead of a table"},
       {"grid", "OUT.csv", "write V-tilde over the (p11, p21, p31) grid (3 states, 2 actions)"},
       {"threshold", "EPS", "stop sweeping when the largest change is below EPS (1e-10)"}});
  if (!cli.parse(argc, argv)) return 0;
  const std::string model_path = cli.required("model");
  const double threshold = cli.number("threshold", 1e-10);
  if (!(threshold > 0)) throw InputError("option --threshold: expected a positive number");

  SamdpModel model = load_samdp(model_path);
  const Samdp& samdp = model.samdp;
  const auto grid_path = cli.value("grid");
  if (grid_path && (samdp.mdp.num_states != 3 || samdp.mdp.num_actions != 2)) {
    throw InputError(model_path +
                     ": --grid needs 3 states and 2 actions (the appendix's toy "
                     "example), the model has " +
                     std::to_string(samdp.mdp.num_states) + " and " +
                     std::to_string(samdp.mdp.num_actions));
  }

  std::string policy_source;
  Policy policy;
  if (auto p = cli.value("policy")) {
    policy = load_policy(*p, samdp);
    policy_source = *p;
  } else if (model.policy) {
    policy = *model.policy;
    policy_source = model_path;
  } else {
    policy =
        deterministic_policy(solve_optimal(samdp.mdp, threshold).greedy, samdp.mdp.num_actions);
    policy_source = "optimal policy of the MDP";
  }

  const Evaluation plain = evaluate_policy(samdp.mdp, policy, threshold);
  const AdversarialEvaluation adv = evaluate_under_optimal_adversary(samdp, policy, threshold);
  if (grid_path) write_file_atomically(*grid_path, grid_csv(samdp, threshold));

  const int S = samdp.mdp.num_states, A = samdp.mdp.num_actions;
  if (cli.flag("json")) {
    nlohmann::ordered_json out, v, v_adv, nu, pi;
    for (int s = 0; s < S; ++s) {
      const std::string& name = samdp.state_names[s];
      v[name] = plain.value(s);
      v_adv[name] = adv.value(s);
      nu[name] = samdp.state_names[adv.adversary[s]];
      pi[name] = std::vector<double>(policy.row(s).data(), policy.row(s).data() + A);
    }
    out["V"] = v;
    out["V_adv"] = v_adv;
    out["adversary"] = nu;
    out["policy"] = pi;
    out["policy_source"] = policy_source;
    out["gamma"] = samdp.mdp.gamma;
    std::cout << out.dump() << "\n";
  } else {
    std::cout << "model: " << model_path << " (gamma " << samdp.mdp.gamma << ")\n"
              << "policy: " << policy_source << "\n\n";
    std::cout << std::left << std::setw(10) << "state" << std::right << std::setw(12) << "V"
              << std::setw(12) << "V_adv"
              << "  " << std::left << std::setw(10) << "nu*(s)";
    for (const std::string& a : samdp.action_names)
      std::cout << std::right << std::setw(9) << ("pi(" + a + ")");
    std::cout << "\n" << std::fixed << std::setprecision(4);
    for (int s = 0; s < S; ++s) {
      std::cout << std::left << std::setw(10) << samdp.state_names[s] << std::right << std::setw(12)
                << plain.value(s) << std::setw(12) << adv.value(s) << "  " << std::left
                << std::setw(10) << samdp.state_names[adv.adversary[s]] << std::right;
      for (int a = 0; a < A; ++a) std::cout << std::setw(9) << std::setprecision(3) << policy(s, a);
      std::cout << std::setprecision(4) << "\n";
    }
    if (grid_path) std::cout << "\ngrid written to " << *grid_path << "\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return run_tool_main("samdp_solve", [&] { return run(argc, argv); });
}
