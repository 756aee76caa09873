#include "sa_rl/algorithms/ddpg.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "sa_rl/algorithms/off_policy_keys.h"
#include "sa_rl/attacks/ball_search.h"
#include "sa_rl/common/error.h"
#include "sa_rl/nn/losses.h"

namespace sa_rl::algorithms {

using nn::Matrix;
using nn::Tape;
using nn::Var;

namespace {

std::vector<float> positive_floats(const ConfigNode& v) {
  const ConfigNode list = v.as_sequence();
  if (list.size() > (1u << 16)) v.fail("expected at most 65536 values");
  std::vector<float> out;
  for (size_t i = 0; i < list.size(); ++i)
    out.push_back(static_cast<float>(number_in_range(list[i], 0, 1e30)));
  return out;
}

}  // namespace

DdpgConfig DdpgConfig::from_config(const ConfigNode& node) {
  using C = DdpgConfig;
  using V = ConfigNode;
  static const KeyTable<DdpgConfig> table = KeyTable<DdpgConfig>{{
      {"hidden",
       [](const V& v, C& c) {
         const ConfigNode list = v.as_sequence();
         if (list.size() > 16) v.fail("expected at most 16 hidden layers");
         c.hidden.clear();
         for (size_t i = 0; i < list.size(); ++i)
           c.hidden.push_back(int_in_range(list[i], 1, 1 << 14));
       }},
      {"actor_lr", [](const V& v, C& c) { c.actor_lr = number_in_range(v, 0, 1, true); }},
      {"critic_lr", [](const V& v, C& c) { c.critic_lr = number_in_range(v, 0, 1, true); }},
      {"tau", [](const V& v, C& c) { c.tau = number_in_range(v, 0, 1, true); }},
      {"output_init_scale",
       [](const V& v, C& c) { c.output_init_scale = number_in_range(v, 0, 1e3, true); }},
      {"ou_theta", [](const V& v, C& c) { c.ou_theta = number_in_range(v, 0, 1e3); }},
      {"ou_sigma", [](const V& v, C& c) { c.ou_sigma = number_in_range(v, 0, 1e3); }},
      {"ou_dt", [](const V& v, C& c) { c.ou_dt = number_in_range(v, 0, 1, true); }},
      {"regularizer",
       [](const V& v, C& c) {
         c.regularizer = read_regularizer(v, {Regularizer::kSgld, Regularizer::kConvex});
       }},
      {"robust_eps", [](const V& v, C& c) { c.robust_eps = number_in_range(v, 0, 1e6); }},
      {"sgld_steps", [](const V& v, C& c) { c.sgld_steps = int_in_range(v, 1, 1000); }},
      {"sgld_beta", [](const V& v, C& c) { c.sgld_beta = number_in_range(v, 0, 1e6); }},
      {"update_threads", [](const V& v, C& c) { c.update_threads = int_in_range(v, 1, 64); }},
      {"state_std", [](const V& v, C& c) { c.state_std = positive_floats(v); }},
      {"action_std", [](const V& v, C& c) { c.action_std = positive_floats(v); }},
  }}.with(off_policy_keys());
  DdpgConfig c;
  table.read(node, c);
  if (c.ou_theta * c.ou_dt >= 2) node["ou_theta"].fail("expected ou_theta * ou_dt < 2");
  check_regularized_has_eps(node, c);
  return c;
}

void DdpgConfig::check_sizes(int observation_size, int action_size) const {
  if (!state_std.empty() && static_cast<int>(state_std.size()) != observation_size) {
    throw InputError("state_std: " + std::to_string(state_std.size()) + " values for " +
                     std::to_string(observation_size) + " observation dimensions");
  }
  if (regularizer != Regularizer::kNone && state_std.empty()) {
    throw InputError(
        "state_std: required by the regularizer (eps is in units of the state std; "
        "compute it with `./sarl run state_stats`)");
  }
  if (!action_std.empty() && static_cast<int>(action_std.size()) != action_size) {
    throw InputError("action_std: " + std::to_string(action_std.size()) + " values for " +
                     std::to_string(action_size) + " action dimensions");
  }
  for (float v : action_std) {
    if (!(v > 0)) throw InputError("action_std: expected values > 0");
  }
}

namespace {
double ramp(const DdpgConfig& c, int64_t env_steps) {
  if (env_steps < c.eps_start_steps) return 0.0;
  if (c.eps_ramp_steps <= 0) return 1.0;
  return std::min(1.0, static_cast<double>(env_steps - c.eps_start_steps) /
                           static_cast<double>(c.eps_ramp_steps));
}
}  // namespace

double DdpgConfig::eps_at(int64_t env_steps) const {
  return regularizer == Regularizer::kNone ? 0.0 : robust_eps * ramp(*this, env_steps);
}

double DdpgConfig::ibp_weight_at(int64_t env_steps) const { return ramp(*this, env_steps); }

namespace {

// PyTorch's default init inside, the last layer orthogonal x scale with zero bias.
void initialize_reference(nn::Network& net, Rng& rng, double output_scale) {
  net.initialize_uniform(rng);
  nn::Network last = net;
  last.initialize_orthogonal(rng, 1.0, output_scale);
  const auto& tensors = net.layout().tensors;
  for (size_t t = tensors.size() - 2; t < tensors.size(); ++t) {
    const nn::ParameterTensor& p = tensors[t];
    std::copy_n(last.parameters().begin() + static_cast<long>(p.offset), p.size,
                net.parameters().begin() + static_cast<long>(p.offset));
  }
}

nn::AdamOptions adam(double lr) {
  nn::AdamOptions o;
  o.learning_rate = static_cast<float>(lr);
  return o;
}

Matrix concat(const Matrix& a, const Matrix& b) {
  Matrix out(a.rows(), a.cols() + b.cols());
  out << a, b;
  return out;
}

}  // namespace

nn::Network make_ddpg_actor(int observation_size, int action_size, const DdpgConfig& config,
                            Rng& rng) {
  nn::Network net = nn::Network::mlp(observation_size, config.hidden, action_size,
                                     nn::Activation::kRelu, nn::Activation::kTanh);
  initialize_reference(net, rng, config.output_init_scale);
  return net;
}

nn::Network make_ddpg_critic(int observation_size, int action_size, const DdpgConfig& config,
                             Rng& rng) {
  nn::Network net = nn::Network::mlp(observation_size + action_size, config.hidden, 1,
                                     nn::Activation::kRelu, nn::Activation::kIdentity);
  initialize_reference(net, rng, config.output_init_scale);
  return net;
}

Matrix sa_ddpg_sgld_states(const nn::Network& actor, const Matrix& states,
                           const Matrix& clean_actions, double eps, const DdpgConfig& c, Rng& rng) {
  attacks::SgldOptions o;
  o.steps = c.sgld_steps;
  o.beta = c.sgld_beta;
  o.noise = attacks::SgldOptions::Noise::kDecaying;
  o.start = attacks::SgldOptions::Start::kSignStep;
  return attacks::maximize_in_ball(states, eps, attacks::action_divergence(actor, clean_actions), o,
                                   rng, std::nullopt, c.state_std);
}

Var<float> sgld_action_change(Tape<float>& t, const nn::Network& actor, const Matrix& perturbed,
                              Var<float> clean, std::vector<float>* grad) {
  return nn::mean(nn::square(actor.forward(t, t.constant(perturbed), grad) - clean));
}

Var<float> sa_ddpg_regularizer(Tape<float>& t, const nn::Network& actor, const Matrix& states,
                               Var<float> clean, double eps, double ibp_weight, const DdpgConfig& c,
                               Rng& rng, std::vector<float>* grad) {
  if (static_cast<int>(c.state_std.size()) != states.cols())
    throw std::invalid_argument("sa_ddpg_regularizer: state_std does not match the states");
  if (c.regularizer == Regularizer::kSgld) {
    const Matrix adv = sa_ddpg_sgld_states(actor, states, clean.value(), eps, c, rng);
    return sgld_action_change(t, actor, adv, clean, grad);
  }
  if (c.regularizer != Regularizer::kConvex)
    throw std::invalid_argument("sa_ddpg_regularizer: no regularizer configured");
  std::vector<float> radius(c.state_std.size());
  for (size_t i = 0; i < radius.size(); ++i) radius[i] = static_cast<float>(eps * c.state_std[i]);
  const bounds::InputBox<float> box = bounds::linf_box<float>(states, radius);
  const bounds::OutputBounds<float> b = bounds::monotone_head_bounds(
      t, actor, box, static_cast<float>(ibp_weight), c.convex_inner, grad);
  return nn::mean(nn::square(nn::maximum(b.upper - clean, clean - b.lower)));
}

DdpgLearner::DdpgLearner(int observation_size, int action_size, const DdpgConfig& config,
                         uint64_t seed)
    : config_(config),
      rng_(seed),
      actor_opt_(0, adam(config.actor_lr)),
      critic_opt_(0, adam(config.critic_lr)) {
  config_.check_sizes(observation_size, action_size);
  Rng init = rng_.split(1);
  actor_ = make_ddpg_actor(observation_size, action_size, config_, init);
  critic_ = make_ddpg_critic(observation_size, action_size, config_, init);
  target_actor_ = actor_;
  target_critic_ = critic_;
  actor_opt_ = nn::Adam(actor_.layout().total, adam(config.actor_lr));
  critic_opt_ = nn::Adam(critic_.layout().total, adam(config.critic_lr));
  actor_grad_.assign(actor_.layout().total, 0.0f);
  critic_grad_.assign(critic_.layout().total, 0.0f);
}

void DdpgLearner::restore(const nn::Network& actor, const nn::Network& critic,
                          const nn::Network& target_actor, const nn::Network& target_critic) {
  if (!(actor.layout() == actor_.layout()) || !(target_actor.layout() == actor_.layout()) ||
      !(critic.layout() == critic_.layout()) || !(target_critic.layout() == critic_.layout())) {
    throw InputError("ddpg: the restored networks do not match the configured shapes");
  }
  actor_ = actor;
  critic_ = critic;
  target_actor_ = target_actor;
  target_critic_ = target_critic;
}

DdpgStats DdpgLearner::update(const TransitionBatch& batch, int64_t env_steps) {
  const Eigen::Index n = batch.states.rows();
  if (n == 0 || batch.actions.rows() != n || batch.rewards.rows() != n ||
      batch.next_states.rows() != n || batch.done.rows() != n ||
      batch.states.cols() != actor_.input_size() || batch.actions.cols() != actor_.output_size()) {
    throw std::invalid_argument("DdpgLearner::update: inconsistent batch");
  }
  DdpgStats stats;
  // Critic: 0.5 (Q(s, a) - y)^2 with y = r + gamma (1 - done) Q'(s', mu'(s')).
  {
    const Matrix next_q =
        target_critic_.predict(concat(batch.next_states, target_actor_.predict(batch.next_states)));
    const Matrix target = batch.rewards.array() + static_cast<float>(config_.gamma) *
                                                      (1.0f - batch.done.array()) * next_q.array();
    std::fill(critic_grad_.begin(), critic_grad_.end(), 0.0f);
    Tape<float> t;
    Var<float> q =
        critic_.forward(t, t.constant(concat(batch.states, batch.actions)), &critic_grad_);
    Var<float> loss = nn::mse_loss(q, target) * 0.5f;
    t.backward(loss);
    critic_opt_.step(critic_.parameters(), critic_grad_);
    stats.critic_loss = loss.value()(0, 0);
    stats.q_mean = q.value().mean();
  }
  // Actor: -mean Q(s, mu(s)) with the just-updated critic, + kappa R; with update_threads > 1 in
  // shards of the batch, each its share of both means, the gradients summed.
  {
    const double eps = config_.eps_at(env_steps);
    stats.robust_eps = eps;
    const int shards = static_cast<int>(std::min<Eigen::Index>(config_.update_threads, n));
    if (shards > 1 && (!pool_ || pool_->size() != shards))
      pool_ = std::make_shared<ThreadPool>(shards);
    shard_grads_.resize(static_cast<size_t>(shards));
    std::vector<Rng> rngs;
    if (shards > 1 && eps > 1e-10) {  // the learner's stream stays on this thread
      for (int k = 0; k < shards; ++k) rngs.emplace_back(rng_.next_u64());
    }
    std::vector<double> actor_loss(static_cast<size_t>(shards)), regularizer(actor_loss),
        seconds(actor_loss);
    auto part = [&](int k) {
      const Eigen::Index begin = n * k / shards, rows = n * (k + 1) / shards - begin;
      const float share = static_cast<float>(rows) / static_cast<float>(n);
      std::vector<float>& grad = shards == 1 ? actor_grad_ : shard_grads_[k];
      grad.assign(actor_.layout().total, 0.0f);
      const Matrix states = shards == 1 ? batch.states : Matrix(batch.states.middleRows(begin, rows));
      Tape<float> t;
      Var<float> s = t.constant(states);
      Var<float> a = actor_.forward(t, s, &grad);
      Var<float> loss = nn::ddpg_actor_loss(critic_.forward(t, nn::concat_cols(s, a)));
      if (shards > 1) loss = loss * share;
      actor_loss[k] = loss.value()(0, 0);
      if (eps > 1e-10) {
        const auto start = std::chrono::steady_clock::now();
        Var<float> r = sa_ddpg_regularizer(t, actor_, states, a, eps,
                                           config_.ibp_weight_at(env_steps), config_,
                                           shards > 1 ? rngs[k] : rng_, &grad);
        if (shards > 1) r = r * share;
        regularizer[k] = r.value()(0, 0);
        loss = loss + r * static_cast<float>(config_.kappa);
        t.backward(loss);
        seconds[k] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      } else {
        t.backward(loss);
      }
    };
    if (shards == 1) {
      part(0);
    } else {
      pool_->parallel_for(shards, part);
      actor_grad_ = shard_grads_[0];
      for (int k = 1; k < shards; ++k)
        for (size_t i = 0; i < actor_grad_.size(); ++i) actor_grad_[i] += shard_grads_[k][i];
    }
    for (int k = 0; k < shards; ++k) {
      stats.actor_loss += actor_loss[k];
      stats.regularizer += regularizer[k];
      stats.regularizer_seconds = std::max(stats.regularizer_seconds, seconds[k]);
    }
    actor_opt_.step(actor_.parameters(), actor_grad_);
  }
  soft_update(target_critic_, critic_, config_.tau);
  soft_update(target_actor_, actor_, config_.tau);
  return stats;
}

double DdpgLearner::regularizer_value(const Matrix& states, double eps, Regularizer which,
                                      double ibp_weight) {
  if (which == Regularizer::kNone || eps <= 0) return 0;
  DdpgConfig c = config_;
  c.regularizer = which;
  Tape<float> t(false);
  Var<float> clean = t.constant(actor_.predict(states));
  return sa_ddpg_regularizer(t, actor_, states, clean, eps, ibp_weight, c, rng_, nullptr)
      .value()(0, 0);
}

void soft_update(nn::Network& target, const nn::Network& source, double tau) {
  if (!(target.layout() == source.layout()))
    throw std::invalid_argument("soft_update: the networks differ in shape");
  std::vector<float>& t = target.parameters();
  const std::vector<float>& s = source.parameters();
  const float a = static_cast<float>(tau), b = 1.0f - a;
  for (size_t i = 0; i < t.size(); ++i) t[i] = b * t[i] + a * s[i];
}

}  // namespace sa_rl::algorithms
