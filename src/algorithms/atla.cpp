#include "sa_rl/algorithms/atla.h"

#include <memory>
#include <stdexcept>

#include "sa_rl/attacks/attack.h"
#include "sa_rl/common/error.h"

namespace sa_rl::algorithms {

AtlaConfig AtlaConfig::from_config(const ConfigNode& node) {
  AtlaConfig c;
  const std::vector<std::string> allowed = {"eps", "agent_iterations", "adversary_iterations",
                                            "agent", "adversary"};
  if (!node.is_map()) node.fail("expected a map with keys agent and adversary");
  for (const std::string& key : node.keys()) {
    const ConfigNode v = node[key];
    if (key == "eps") {
      c.eps = number_in_range(v, 0.0, 1e6, true);
    } else if (key == "agent_iterations") {
      c.agent_iterations = int_in_range(v, 1, 1000);
    } else if (key == "adversary_iterations") {
      c.adversary_iterations = int_in_range(v, 1, 1000);
    } else if (key == "agent") {
      c.agent = PpoConfig::from_config(v.as_map());
    } else if (key == "adversary") {
      const ConfigNode m = v.as_map();
      if (m.has("steps_per_iteration"))
        m["steps_per_iteration"].fail(
            "the adversary's rollouts are the agent's size: set agent.steps_per_iteration");
      c.adversary = PpoConfig::from_config(m);
      if (c.adversary.regularizer != Regularizer::kNone)
        m["regularizer"].fail("the adversary trains without a regularizer: expected none");
    } else {
      fail_unknown_key(v, allowed);
    }
  }
  if (!node.has("agent") || !node.has("adversary"))
    node.fail("expected both maps agent and adversary");
  c.adversary.steps_per_iteration = c.agent.steps_per_iteration;
  return c;
}

const char* atla_role_name(AtlaRole role) {
  return role == AtlaRole::kAgent ? "agent" : "adversary";
}

AtlaSchedule::AtlaSchedule(long rounds, int agent_iterations, int adversary_iterations)
    : rounds_(rounds), agent_(agent_iterations), adversary_(adversary_iterations) {
  if (rounds < 1 || agent_iterations < 1 || adversary_iterations < 1)
    throw InputError("ATLA: rounds and iterations per round must be >= 1");
}

AtlaRole AtlaSchedule::role(long phase) const {
  if (phase < 0 || phase >= phases()) throw std::out_of_range("ATLA: phase outside the run");
  return phase % (agent_ + adversary_) < agent_ ? AtlaRole::kAgent : AtlaRole::kAdversary;
}

long AtlaSchedule::done_before(AtlaRole role, long phase) const {
  const long round = phase / (agent_ + adversary_), within = phase % (agent_ + adversary_);
  if (role == AtlaRole::kAgent) return round * agent_ + std::min<long>(within, agent_);
  return round * adversary_ + std::max<long>(0, within - agent_);
}

double AtlaSchedule::progress(long phase) const {
  const AtlaRole r = role(phase);
  return static_cast<double>(done_before(r, phase)) / static_cast<double>(total(r));
}

Perturbation sampled_adversary_perturbation(const GaussianPolicy& adversary,
                                            const nn::ObservationFilter* adversary_filter,
                                            double eps, float clip, Rng& rng) {
  if (adversary.mean.input_size() != adversary.mean.output_size())
    throw InputError("ATLA adversary: expected a network from states to one value per state entry");
  return [&adversary, adversary_filter, eps, clip, &rng](const nn::Matrix& obs) {
    if (obs.cols() != adversary.mean.input_size())
      throw std::invalid_argument("ATLA adversary: observations of the wrong size");
    const nn::Matrix u = adversary.sample(
        adversary_filter != nullptr ? adversary_filter->normalize(obs) : obs, rng, nullptr);
    return nn::Matrix(
        attacks::squashed_perturbation(obs, u, eps, {}).cwiseMax(-clip).cwiseMin(clip));
  };
}

}  // namespace sa_rl::algorithms
