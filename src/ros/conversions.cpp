#include "sa_rl/ros/conversions.h"

#include <cmath>
#include <sstream>

#include "sa_rl/attacks/attack.h"
#include "sa_rl/bounds/bounds.h"
#include "sa_rl/algorithms/trainer.h"
#include "sa_rl/common/error.h"

namespace sa_rl::ros_bridge {

NetworkParams to_msg(const nn::Network& network) {
  NetworkParams msg;
  msg.architecture = nn::architecture_to_json(network).dump();
  msg.parameters = network.parameters();
  return msg;
}

NetworkParams to_msg(const nn::RecurrentNetwork& network) {
  NetworkParams msg;
  msg.architecture = nn::recurrent_architecture_to_json(network).dump();
  msg.parameters = nn::recurrent_parameters(network);
  return msg;
}

namespace {

// The message's architecture as JSON, its parameters checked finite.
nlohmann::json checked_architecture(const NetworkParams& msg) {
  if (msg.architecture.size() > kMaxArchitectureBytes)
    throw InputError("architecture: more than " + std::to_string(kMaxArchitectureBytes) + " bytes");
  nlohmann::json architecture;
  try {
    architecture = nlohmann::json::parse(msg.architecture);
  } catch (const nlohmann::json::exception&) {
    throw InputError("architecture: not valid JSON");
  }
  for (size_t i = 0; i < msg.parameters.size(); ++i) {
    if (!std::isfinite(msg.parameters[i]))
      throw InputError("parameters[" + std::to_string(i) + "]: not finite");
  }
  return architecture;
}

}  // namespace

nn::Network network_from_msg(const NetworkParams& msg) {
  return nn::network_from_architecture(checked_architecture(msg), msg.parameters);
}

nn::RecurrentNetwork recurrent_network_from_msg(const NetworkParams& msg) {
  return nn::recurrent_network_from_architecture(checked_architecture(msg), msg.parameters);
}

ObservationFilterState to_msg(const nn::ObservationFilter& filter) {
  ObservationFilterState msg;
  msg.count = filter.stats().count();
  msg.mean = filter.stats().mean();
  msg.m2 = filter.stats().m2();
  msg.clip = filter.clip();
  return msg;
}

nn::ObservationFilter filter_from_msg(const ObservationFilterState& msg, int size) {
  if (static_cast<int>(msg.mean.size()) != size || static_cast<int>(msg.m2.size()) != size) {
    throw InputError("observation_filter: " + std::to_string(msg.mean.size()) + " means and " +
                     std::to_string(msg.m2.size()) + " m2 values, expected " +
                     std::to_string(size));
  }
  for (size_t i = 0; i < msg.mean.size(); ++i) {
    if (!std::isfinite(msg.mean[i]) || !std::isfinite(msg.m2[i]) || msg.m2[i] < 0) {
      throw InputError("observation_filter: non-finite or negative statistics");
    }
  }
  if (!(msg.clip > 0) || !std::isfinite(msg.clip))
    throw InputError("observation_filter.clip: expected > 0");
  nn::ObservationFilter filter(size, msg.clip);
  filter.stats().restore(msg.count, msg.mean, msg.m2);
  filter.set_frozen(true);
  return filter;
}

PolicyParams to_msg(const PolicySnapshot& s) {
  PolicyParams msg;
  msg.version = s.version;
  msg.algorithm = s.algorithm;
  msg.policy_kind = algorithms::policy_kind_name(s.kind);
  msg.policy = s.policy.recurrent ? to_msg(*s.policy.recurrent) : to_msg(s.policy.network);
  msg.log_std = s.policy.log_std;
  if (s.value) msg.value = to_msg(*s.value);
  if (s.recurrent_value) msg.value = to_msg(*s.recurrent_value);
  if (s.policy.observation_filter) msg.observation_filter = to_msg(*s.policy.observation_filter);
  msg.eps_scale = s.policy.eps_scale;
  msg.action_scale = s.policy.action_scale;
  msg.warmup = s.warmup;
  msg.ou_theta = s.exploration.theta;
  msg.ou_sigma = s.exploration.sigma;
  msg.ou_dt = s.exploration.dt;
  msg.epsilon = s.epsilon;
  msg.adv_ratio = s.adv_ratio;
  msg.adv_eps = s.adv_eps;
  msg.adv_steps = s.adv_steps;
  msg.atla_role = s.atla_role;
  if (s.atla_adversary) {
    msg.atla_adversary = s.atla_adversary->recurrent ? to_msg(*s.atla_adversary->recurrent)
                                                     : to_msg(s.atla_adversary->network);
    msg.atla_adversary_log_std = s.atla_adversary->log_std;
    if (s.atla_adversary->observation_filter)
      msg.atla_adversary_filter = to_msg(*s.atla_adversary->observation_filter);
  }
  if (s.atla_adversary_value) msg.atla_adversary_value = to_msg(*s.atla_adversary_value);
  if (s.atla_adversary_recurrent_value)
    msg.atla_adversary_value = to_msg(*s.atla_adversary_recurrent_value);
  msg.atla_eps = s.atla_eps;
  if (s.atla_adversary) msg.atla_adversary_kind = algorithms::adversary_kind_name(s.atla_adversary_kind);
  return msg;
}

namespace {

// ATLA's fields: a role names the policy trained, and then both policies are there, the
// adversary mapping the agent's observations to one value each (PA-ATLA's director: to one per
// action), with its filter, value network and a budget > 0.
void atla_from_msg(const PolicyParams& msg, PolicySnapshot& s) {
  if (msg.atla_role.empty()) {
    if (!msg.atla_adversary.architecture.empty())
      throw InputError("atla_adversary: given without an atla_role");
    return;
  }
  if (msg.atla_role != "agent" && msg.atla_role != "adversary")
    throw InputError("atla_role: expected agent, adversary or empty, got '" + msg.atla_role + "'");
  if (!(msg.atla_eps > 0) || !std::isfinite(msg.atla_eps))
    throw InputError("atla_eps: expected a number > 0");
  const int obs = s.policy.input_size();
  const bool recurrent = is_recurrent(s);  // both policies are then recurrent
  const algorithms::AdversaryKind kind =
      msg.atla_adversary_kind.empty()
          ? algorithms::AdversaryKind::kState
          : algorithms::parse_adversary_kind(msg.atla_adversary_kind, "atla_adversary_kind");
  const int outputs = kind == algorithms::AdversaryKind::kState ? obs : s.policy.output_size();
  if (recurrent && kind != algorithms::AdversaryKind::kState)
    throw InputError("atla_adversary_kind: a recurrent agent's adversary is SA-RL's");
  nn::NetworkFile adversary;
  try {
    if (recurrent)
      adversary.recurrent = recurrent_network_from_msg(msg.atla_adversary);
    else
      adversary.network = network_from_msg(msg.atla_adversary);
  } catch (const InputError& e) {
    throw InputError(std::string("atla_adversary.") + e.what());
  }
  if (adversary.input_size() != obs || adversary.output_size() != outputs)
    throw InputError("atla_adversary: expected a network from the policy's " + std::to_string(obs) +
                     " inputs to " + std::to_string(outputs) + " outputs (" +
                     algorithms::adversary_kind_name(kind) + ")");
  if (msg.atla_adversary_log_std.size() != static_cast<size_t>(outputs))
    throw InputError(
        "atla_adversary_log_std: " + std::to_string(msg.atla_adversary_log_std.size()) +
        " values, expected " + std::to_string(outputs));
  for (float v : msg.atla_adversary_log_std)
    if (!std::isfinite(v)) throw InputError("atla_adversary_log_std: non-finite value");
  adversary.log_std = msg.atla_adversary_log_std;
  adversary.observation_filter = filter_from_msg(msg.atla_adversary_filter, obs);
  try {
    if (recurrent)
      s.atla_adversary_recurrent_value = recurrent_network_from_msg(msg.atla_adversary_value);
    else
      s.atla_adversary_value = network_from_msg(msg.atla_adversary_value);
  } catch (const InputError& e) {
    throw InputError(std::string("atla_adversary_value.") + e.what());
  }
  const int value_in = recurrent ? s.atla_adversary_recurrent_value->input_size()
                                 : s.atla_adversary_value->input_size();
  const int value_out = recurrent ? s.atla_adversary_recurrent_value->output_size()
                                  : s.atla_adversary_value->output_size();
  if (value_in != obs || value_out != 1)
    throw InputError("atla_adversary_value: expected V over the policy's inputs");
  s.atla_adversary = std::move(adversary);
  s.atla_role = msg.atla_role;
  s.atla_eps = msg.atla_eps;
  s.atla_adversary_kind = kind;
}

}  // namespace

PolicySnapshot snapshot_from_msg(const PolicyParams& msg) {
  PolicySnapshot s;
  s.version = msg.version;
  s.algorithm = msg.algorithm;
  // A message from before the field existed (a recorded bag): the kind of its algorithm.
  s.kind = msg.policy_kind.empty()
               ? algorithms::policy_kind_of_trained(msg.algorithm, "algorithm")
               : algorithms::parse_policy_kind(msg.policy_kind, "policy_kind");
  const bool recurrent = is_recurrent(s);
  try {
    if (recurrent)
      s.policy.recurrent = recurrent_network_from_msg(msg.policy);
    else
      s.policy.network = network_from_msg(msg.policy);
  } catch (const InputError& e) {
    throw InputError(std::string("policy.") + e.what());
  }
  const int obs = s.policy.input_size(), actions = s.policy.output_size();
  if (!msg.log_std.empty()) {
    if (static_cast<int>(msg.log_std.size()) != actions) {
      throw InputError("log_std: " + std::to_string(msg.log_std.size()) + " values, expected " +
                       std::to_string(actions));
    }
    for (float v : msg.log_std) {
      if (!std::isfinite(v)) throw InputError("log_std: non-finite value");
    }
    s.policy.log_std = msg.log_std;
  }
  // The kind and the head agree: a Gaussian samples with its log std, the others have none.
  if (is_deterministic(s) != msg.log_std.empty())
    throw InputError(std::string("log_std: a ") + algorithms::policy_kind_name(s.kind) +
                     " policy " + (msg.log_std.empty() ? "needs one per action" : "has none"));
  if (recurrent) {
    // The actors act and evaluate with the recurrent V as well: it is required.
    try {
      s.recurrent_value = recurrent_network_from_msg(msg.value);
    } catch (const InputError& e) {
      throw InputError(std::string("value.") + e.what());
    }
    if (s.recurrent_value->input_size() != obs || s.recurrent_value->output_size() != 1)
      throw InputError("value: expected a recurrent V over the policy's inputs");
  } else if (!msg.value.architecture.empty()) {
    try {
      s.value = network_from_msg(msg.value);
    } catch (const InputError& e) {
      throw InputError(std::string("value.") + e.what());
    }
    if (s.value->input_size() != obs && s.value->input_size() != obs + actions)
      throw InputError("value: input size is neither the policy's (V) nor state + action (Q)");
  }
  auto scales = [](const std::vector<float>& v, size_t n, const char* name, bool zero_ok) {
    if (!v.empty() && v.size() != n) {
      throw InputError(std::string(name) + ": " + std::to_string(v.size()) + " values, expected " +
                       std::to_string(n));
    }
    for (float x : v) {
      if (!std::isfinite(x) || !(zero_ok ? x >= 0 : x > 0))
        throw InputError(std::string(name) + (zero_ok ? ": expected finite values >= 0"
                                                      : ": expected finite values > 0"));
    }
    return v;
  };
  s.policy.eps_scale = scales(msg.eps_scale, static_cast<size_t>(obs), "eps_scale", true);
  s.policy.action_scale =
      scales(msg.action_scale, static_cast<size_t>(actions), "action_scale", false);
  s.warmup = msg.warmup;
  if (!(msg.epsilon >= 0 && msg.epsilon <= 1))
    throw InputError("epsilon: expected a number in [0, 1]");
  if (!(msg.adv_ratio >= 0 && msg.adv_ratio <= 1) || !(msg.adv_eps >= 0 && msg.adv_eps <= 1) ||
      (msg.adv_ratio > 0 && (msg.adv_steps < 1 || msg.adv_steps > 1000))) {
    throw InputError("adv_*: expected adv_ratio and adv_eps in [0, 1], adv_steps in [1, 1000]");
  }
  s.epsilon = msg.epsilon;
  s.adv_ratio = msg.adv_ratio;
  s.adv_eps = msg.adv_eps;
  s.adv_steps = msg.adv_ratio > 0 ? msg.adv_steps : 10;
  if (is_deterministic(s)) {
    s.exploration = {msg.ou_theta, msg.ou_sigma, msg.ou_dt, 0.0};
    try {
      algorithms::OrnsteinUhlenbeck(1, s.exploration);
    } catch (const InputError& e) {
      throw InputError(std::string("ou_*: ") + e.what());
    }
  }
  if (!msg.observation_filter.mean.empty() || msg.observation_filter.count > 0) {
    s.policy.observation_filter = filter_from_msg(msg.observation_filter, obs);
  }
  atla_from_msg(msg, s);
  return s;
}

std::vector<algorithms::Grant> grants_from_msg(const PolicyParams& msg) {
  const size_t n = msg.share_actor_ids.size();
  if (msg.share_actor_epochs.size() != n || msg.share_grants.size() != n ||
      msg.share_steps.size() != n) {
    throw InputError("share_*: " + std::to_string(n) + " actor ids, " +
                     std::to_string(msg.share_actor_epochs.size()) + " epochs, " +
                     std::to_string(msg.share_grants.size()) + " grants and " +
                     std::to_string(msg.share_steps.size()) + " step counts (expected equal)");
  }
  if (n > kMaxGrants)
    throw InputError("share_*: more than " + std::to_string(kMaxGrants) + " grants");
  std::vector<algorithms::Grant> grants;
  for (size_t k = 0; k < n; ++k) {
    grants.push_back({msg.share_grants[k],
                      {msg.share_actor_ids[k], msg.share_actor_epochs[k]},
                      static_cast<long>(msg.share_steps[k])});
  }
  return grants;
}

void set_grants(PolicyParams& msg, const std::vector<algorithms::Grant>& grants) {
  msg.share_actor_ids.clear();
  msg.share_actor_epochs.clear();
  msg.share_grants.clear();
  msg.share_steps.clear();
  for (const algorithms::Grant& g : grants) {
    msg.share_actor_ids.push_back(g.stream.actor);
    msg.share_actor_epochs.push_back(g.stream.epoch);
    msg.share_grants.push_back(g.id);
    msg.share_steps.push_back(static_cast<uint32_t>(g.steps));
  }
}

namespace {

template <typename V>
std::string size_problem(const char* name, const V& v, size_t expected) {
  if (v.size() == expected) return "";
  return std::string(name) + ": " + std::to_string(v.size()) + " values, expected " +
         std::to_string(expected);
}

template <typename V>
std::string finite_problem(const char* name, const V& v) {
  for (const auto& x : v) {
    if (!std::isfinite(x)) return std::string(name) + ": non-finite value";
  }
  return "";
}

}  // namespace

// TrainStats and TrainingReport have the same fields (the message's header is the caller's).
#define SA_RL_REPORT_FIELDS(X) X(iteration) X(policy_version) X(env_steps) X(steps_per_second) \
  X(mean_return) X(episodes) X(policy_loss) X(value_loss) X(entropy) X(approx_kl) \
  X(clip_fraction) X(update_seconds) X(sa_regularizer) X(sa_eps) X(sa_seconds) X(actors) \
  X(regrants) X(checkpoint_seconds) X(checkpoint_write_seconds) X(updates) X(update_ratio) \
  X(updates_per_second) X(replay_size) X(q_mean) X(atla_role)

TrainStats to_msg(const algorithms::TrainingReport& r) {
  TrainStats s;
#define SA_RL_COPY(f) s.f = r.f;
  SA_RL_REPORT_FIELDS(SA_RL_COPY)
#undef SA_RL_COPY
  return s;
}

algorithms::TrainingReport report_from_msg(const TrainStats& s) {
  algorithms::TrainingReport r;
#define SA_RL_COPY(f) r.f = s.f;
  SA_RL_REPORT_FIELDS(SA_RL_COPY)
#undef SA_RL_COPY
  return r;
}
#undef SA_RL_REPORT_FIELDS

std::string rollout_problem(const Rollout& m) {
  if (m.steps == 0 || m.envs == 0 || m.observation_size == 0 || m.action_size == 0) {
    return "steps, envs, observation_size and action_size must be positive";
  }
  // Sizes from the wire are multiplied only below a cap, so a product cannot wrap around and
  // pass for the length of a shorter array.
  if (m.steps > kMaxRolloutSteps || m.envs > kMaxRolloutEnvs ||
      m.observation_size > kMaxObservationSize || m.action_size > kMaxActionSize) {
    return "steps/envs/observation_size/action_size above their caps (" +
           std::to_string(kMaxRolloutSteps) + "/" + std::to_string(kMaxRolloutEnvs) + "/" +
           std::to_string(kMaxObservationSize) + "/" + std::to_string(kMaxActionSize) + ")";
  }
  const uint64_t tn = static_cast<uint64_t>(m.steps) * m.envs;
  if (tn * m.observation_size > kMaxRolloutValues || tn * m.action_size > kMaxRolloutValues) {
    return "steps x envs x observation_size above the cap of " + std::to_string(kMaxRolloutValues) +
           " values";
  }
  if (m.episode_returns.size() > tn) return "more finished episodes than steps";
  if (m.simulator_state_size > kMaxObservationSize)
    return "simulator_state_size above its cap of " + std::to_string(kMaxObservationSize);
  for (const std::string& p :
       {size_problem("observations", m.observations, tn * m.observation_size),
        size_problem("policy_observations", m.policy_observations, tn * m.observation_size),
        size_problem("actions", m.actions, tn * m.action_size),
        size_problem("rewards", m.rewards, tn),
        size_problem("terminated", m.terminated, tn),
        size_problem("truncated", m.truncated, tn),
        size_problem("perturbed", m.perturbed, tn),
        size_problem("log_probs", m.log_probs, tn),
        size_problem("values", m.values, tn),
        size_problem("final_values", m.final_values, tn),
        size_problem("last_values", m.last_values, m.envs),
        size_problem("episode_lengths", m.episode_lengths, m.episode_returns.size()),
        m.next_observations.empty()
            ? std::string()
            : size_problem("next_observations", m.next_observations, tn * m.observation_size),
        finite_problem("next_observations", m.next_observations),
        size_problem("simulator_states", m.simulator_states, tn * m.simulator_state_size),
        finite_problem("simulator_states", m.simulator_states),
        finite_problem("observations", m.observations),
        finite_problem("policy_observations", m.policy_observations),
        finite_problem("actions", m.actions),
        finite_problem("rewards", m.rewards),
        finite_problem("log_probs", m.log_probs),
        finite_problem("values", m.values),
        finite_problem("final_values", m.final_values),
        finite_problem("last_values", m.last_values),
        finite_problem("episode_returns", m.episode_returns),
        m.recurrent_hidden > kMaxObservationSize
            ? "recurrent_hidden above its cap of " + std::to_string(kMaxObservationSize)
            : std::string(),
        size_problem("policy_h", m.policy_h, static_cast<size_t>(m.envs) * m.recurrent_hidden),
        size_problem("policy_c", m.policy_c, static_cast<size_t>(m.envs) * m.recurrent_hidden),
        size_problem("value_h", m.value_h, static_cast<size_t>(m.envs) * m.recurrent_hidden),
        size_problem("value_c", m.value_c, static_cast<size_t>(m.envs) * m.recurrent_hidden),
        finite_problem("policy_h", m.policy_h), finite_problem("policy_c", m.policy_c),
        finite_problem("value_h", m.value_h), finite_problem("value_c", m.value_c)}) {
    if (!p.empty()) return p;
  }
  return "";
}

namespace {

std::vector<float> flat(const nn::Matrix& m) {
  return std::vector<float>(m.data(), m.data() + m.size());
}

nn::Matrix matrix(const std::vector<float>& v, Eigen::Index rows, Eigen::Index cols) {
  return Eigen::Map<const nn::Matrix>(v.data(), rows, cols);
}


}  // namespace

Rollout to_msg(const algorithms::StepChunk& c, const ChunkOrigin& origin) {
  Rollout m;
  m.actor_id = origin.actor_id;
  m.actor_epoch = origin.actor_epoch;
  m.sequence = origin.sequence;
  m.learner_epoch = origin.learner_epoch;
  m.policy_version = origin.policy_version;
  m.steps = static_cast<uint32_t>(c.steps);
  m.envs = static_cast<uint32_t>(c.envs);
  m.observation_size = static_cast<uint32_t>(c.observations.cols());
  m.action_size = static_cast<uint32_t>(c.actions.cols());
  m.observations = flat(c.raw_observations);
  m.policy_observations = flat(c.observations);
  m.actions = flat(c.actions);
  m.rewards = flat(c.rewards);
  m.terminated = c.terminated;
  m.truncated = c.truncated;
  m.perturbed = c.perturbed;
  if (m.perturbed.empty()) m.perturbed.assign(m.terminated.size(), 0);
  m.log_probs = flat(c.log_probs);
  m.values = flat(c.values);
  m.final_values = flat(c.final_values);
  m.last_values = flat(c.last_values);
  m.next_observations = flat(c.next_raw_observations);
  if (c.simulator_states.size() > 0) {
    m.simulator_state_size = static_cast<uint32_t>(c.simulator_states.cols());
    m.simulator_states.assign(c.simulator_states.data(),
                              c.simulator_states.data() + c.simulator_states.size());
  }
  if (c.policy_h.size() > 0) {
    m.recurrent_hidden = static_cast<uint32_t>(c.policy_h.cols());
    m.policy_h = flat(c.policy_h);
    m.policy_c = flat(c.policy_c);
    m.value_h = flat(c.value_h);
    m.value_c = flat(c.value_c);
  }
  for (const envs::FinishedEpisode& e : c.finished) {
    m.episode_returns.push_back(static_cast<float>(e.episode_return));
    m.episode_lengths.push_back(static_cast<uint32_t>(e.length));
  }
  return m;
}

algorithms::StepChunk chunk_from_msg(const Rollout& m) {
  const std::string problem = rollout_problem(m);
  if (!problem.empty()) throw InputError(problem);
  algorithms::StepChunk c;
  c.steps = static_cast<int>(m.steps);
  c.envs = static_cast<int>(m.envs);
  const Eigen::Index rows = static_cast<Eigen::Index>(m.steps) * m.envs;
  c.raw_observations = matrix(m.observations, rows, m.observation_size);
  c.observations = matrix(m.policy_observations, rows, m.observation_size);
  c.actions = matrix(m.actions, rows, m.action_size);
  c.rewards = matrix(m.rewards, rows, 1);
  c.log_probs = matrix(m.log_probs, rows, 1);
  c.values = matrix(m.values, rows, 1);
  c.final_values = matrix(m.final_values, rows, 1);
  c.last_values = matrix(m.last_values, m.envs, 1);
  c.terminated = m.terminated;
  c.truncated = m.truncated;
  c.perturbed = m.perturbed;
  if (!m.next_observations.empty())
    c.next_raw_observations = matrix(m.next_observations, rows, m.observation_size);
  if (m.simulator_state_size > 0) {
    c.simulator_states =
        Eigen::Map<const nn::MatrixD>(m.simulator_states.data(), rows, m.simulator_state_size);
  }
  if (m.recurrent_hidden > 0) {
    const Eigen::Index h = m.recurrent_hidden;
    c.policy_h = matrix(m.policy_h, m.envs, h);
    c.policy_c = matrix(m.policy_c, m.envs, h);
    c.value_h = matrix(m.value_h, m.envs, h);
    c.value_c = matrix(m.value_c, m.envs, h);
  }
  for (size_t k = 0; k < m.episode_returns.size(); ++k) {
    c.finished.push_back({0, m.episode_returns[k], static_cast<int>(m.episode_lengths[k]), false});
  }
  return c;
}

std::optional<RequestProblem> observation_batch_problem(uint32_t batch, uint32_t observation_size,
                                                        const std::vector<float>& observations,
                                                        int expected_size) {
  if (batch == 0 || observation_size == 0 || batch > kMaxRolloutValues ||
      observation_size > kMaxObservationSize ||
      observations.size() != static_cast<uint64_t>(batch) * observation_size) {
    return RequestProblem{"request.size", "observations: " + std::to_string(observations.size()) +
                                              " values for batch " + std::to_string(batch) +
                                              " x observation_size " +
                                              std::to_string(observation_size)};
  }
  if (expected_size > 0 && static_cast<int>(observation_size) != expected_size) {
    return RequestProblem{"request.dimension", "observation_size " +
                                                   std::to_string(observation_size) +
                                                   " does not match the policy's input size " +
                                                   std::to_string(expected_size)};
  }
  for (float v : observations) {
    if (!std::isfinite(v))
      return RequestProblem{"request.values", "observations: non-finite value"};
  }
  return std::nullopt;
}

std::optional<RequestProblem> perturb_request_problem(const Perturb::Request& req,
                                                      int expected_size) {
  if (!attacks::is_attack_name(req.attack)) {
    std::string names;
    for (const std::string& n : attacks::attack_names()) names += (names.empty() ? "" : ", ") + n;
    return RequestProblem{"request.attack", "attack: expected one of " + names + ", got '" +
                                                req.attack.substr(0, 64) + "'"};
  }
  if (!(req.eps >= 0) || !std::isfinite(req.eps)) {
    return RequestProblem{"request.eps",
                          "eps: expected a finite number >= 0, got " + std::to_string(req.eps)};
  }
  if (auto problem = observation_batch_problem(req.batch, req.observation_size, req.observations,
                                               expected_size))
    return problem;
  if (req.victim_hidden > kMaxObservationSize)
    return RequestProblem{"request.victim_state", "victim_hidden above its cap of " +
                                                      std::to_string(kMaxObservationSize)};
  const size_t n = static_cast<size_t>(req.batch) * req.victim_hidden;
  for (const std::string& p :
       {size_problem("victim_policy_h", req.victim_policy_h, n),
        size_problem("victim_policy_c", req.victim_policy_c, n),
        size_problem("victim_value_h", req.victim_value_h, n),
        size_problem("victim_value_c", req.victim_value_c, n),
        finite_problem("victim_policy_h", req.victim_policy_h),
        finite_problem("victim_policy_c", req.victim_policy_c),
        finite_problem("victim_value_h", req.victim_value_h),
        finite_problem("victim_value_c", req.victim_value_c)}) {
    if (!p.empty()) return RequestProblem{"request.victim_state", p};
  }
  return std::nullopt;
}

std::optional<RequestProblem> certify_request_problem(const Certify::Request& req,
                                                      int expected_size) {
  if (!req.kind.empty() && req.kind != "kl" && req.kind != "action" && req.kind != "dqn") {
    return RequestProblem{"request.kind",
                          "kind: expected kl, action or dqn, got '" + req.kind.substr(0, 64) + "'"};
  }
  if (!req.method.empty()) {
    try {
      bounds::method_from_string(req.method);
    } catch (const InputError& e) {
      return RequestProblem{"request.method", e.what()};
    }
  }
  if (!(req.eps >= 0) || !std::isfinite(req.eps))
    return RequestProblem{"request.eps", "eps: expected a finite number >= 0"};
  return observation_batch_problem(req.batch, req.observation_size, req.observations,
                                   expected_size);
}

}  // namespace sa_rl::ros_bridge
