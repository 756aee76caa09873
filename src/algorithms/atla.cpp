#include "sa_rl/algorithms/atla.h"

#include <memory>
#include <stdexcept>

#include "sa_rl/attacks/attack.h"
#include "sa_rl/attacks/paad.h"
#include "sa_rl/common/error.h"

namespace sa_rl::algorithms {

AtlaConfig AtlaConfig::from_config(const ConfigNode& node) {
  using C = AtlaConfig;
  using V = ConfigNode;
  static const KeyTable<AtlaConfig> table{{
      {"eps", [](const V& v, C& c) { c.eps = number_in_range(v, 0.0, 1e6, true); }},
      {"agent_iterations", [](const V& v, C& c) { c.agent_iterations = int_in_range(v, 1, 1000); }},
      {"adversary_iterations",
       [](const V& v, C& c) { c.adversary_iterations = int_in_range(v, 1, 1000); }},
      {"adversary_kind",
       [](const V& v, C& c) {
         try {
           c.adversary_kind = parse_adversary_kind(v.as_string(), "adversary_kind");
         } catch (const InputError& e) {
           v.fail(e.what());
         }
       }},
      {"history_length",
       [](const V& v, C& c) { c.history_length = int_in_range(v, 0, 100000); }},
      {"agent", [](const V& v, C& c) { c.agent = PpoConfig::from_config(v.as_map()); }},
      {"adversary",
       [](const V& v, C& c) {
         const ConfigNode m = v.as_map();
         if (m.has("steps_per_iteration"))
           m["steps_per_iteration"].fail(
               "the adversary's rollouts are the agent's size: set agent.steps_per_iteration");
         c.adversary = PpoConfig::from_config(m);
         if (c.adversary.regularizer != Regularizer::kNone)
           m["regularizer"].fail("the adversary trains without a regularizer: expected none");
       }},
  }};
  if (!node.is_map()) node.fail("expected a map with keys agent and adversary");
  AtlaConfig c;
  table.read(node, c);
  if (!node.has("agent") || !node.has("adversary"))
    node.fail("expected both maps agent and adversary");
  c.adversary.steps_per_iteration = c.agent.steps_per_iteration;
  if (c.history_length > 0) {
    // LSTM policies (recurrent_ppo.h): full-batch epochs, two hidden sizes, sgld only.
    if (c.adversary_kind != AdversaryKind::kState)
      node["history_length"].fail("recurrent policies with PA-AD's director are not implemented");
    for (const char* role : {"agent", "adversary"}) {
      const ConfigNode m = node[role].as_map();
      const PpoConfig& p = std::string(role) == "agent" ? c.agent : c.adversary;
      if (m.has("minibatches"))
        m["minibatches"].fail(
            "with history_length, each epoch is one full-batch step (the reference's); remove it");
      if (p.hidden.size() != 2)
        m["hidden"].fail("a recurrent network takes two sizes (embedding, LSTM)");
      if (p.regularizer != Regularizer::kNone && p.regularizer != Regularizer::kSgld)
        m["regularizer"].fail("recurrent policies take sgld only (the reference's)");
    }
  }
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

Perturbation sampled_director_perturbation(const GaussianPolicy& director,
                                           const nn::ObservationFilter* director_filter,
                                           const nn::Network& agent_mean, double eps, float clip,
                                           Rng& rng) {
  if (director.mean.input_size() != agent_mean.input_size() ||
      director.mean.output_size() != agent_mean.output_size())
    throw InputError("PA-ATLA director: expected a network from states to one value per action");
  return [&director, director_filter, &agent_mean, eps, clip, &rng](const nn::Matrix& obs) {
    if (obs.cols() != director.mean.input_size())
      throw std::invalid_argument("PA-ATLA director: observations of the wrong size");
    const nn::Matrix d = director.sample(
        director_filter != nullptr ? director_filter->normalize(obs) : obs, rng, nullptr);
    return nn::Matrix(attacks::paad_perturb(agent_mean, obs, d, eps, {}, attacks::PaadActorOptions{},
                                            rng)
                          .cwiseMax(-clip)
                          .cwiseMin(clip));
  };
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

Perturbation sampled_recurrent_adversary_perturbation(
    const RecurrentGaussianPolicy& adversary, const nn::ObservationFilter* adversary_filter,
    double eps, float clip, Rng& rng) {
  if (adversary.mean.input_size() != adversary.mean.output_size())
    throw InputError("ATLA adversary: expected a network from states to one value per state entry");
  // Its LSTM state, one row per env copy, carried from call to call (as the reference, which
  // does not reset it at the agent's episode ends).
  auto state = std::make_shared<nn::LstmState<float>>();
  return [&adversary, adversary_filter, eps, clip, &rng, state](const nn::Matrix& obs) {
    if (obs.cols() != adversary.mean.input_size())
      throw std::invalid_argument("ATLA adversary: observations of the wrong size");
    if (state->h.rows() != obs.rows())
      *state = nn::LstmState<float>::zeros(obs.rows(), adversary.mean.hidden_size());
    const nn::Matrix u = adversary.act(
        adversary_filter != nullptr ? adversary_filter->normalize(obs) : obs, *state, false, rng);
    return nn::Matrix(
        attacks::squashed_perturbation(obs, u, eps, {}).cwiseMax(-clip).cwiseMin(clip));
  };
}

}  // namespace sa_rl::algorithms
