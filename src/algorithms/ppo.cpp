#include "sa_rl/algorithms/ppo.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>

#include "sa_rl/algorithms/minibatches.h"
#include "sa_rl/attacks/ball_search.h"
#include "sa_rl/bounds/bounds.h"
#include "sa_rl/bounds/certificates.h"
#include "sa_rl/common/error.h"
#include "sa_rl/nn/distributions.h"
#include "sa_rl/nn/losses.h"

namespace sa_rl::algorithms {

using nn::Matrix;
using nn::Tape;
using nn::Var;

const KeyTable<PpoConfig>& ppo_keys() {
  using C = PpoConfig;
  using V = ConfigNode;
  auto positive_int = [](const V& n, int max_value) { return int_in_range(n, 1, max_value); };
  static const KeyTable<PpoConfig> table{{
      {"steps_per_iteration",
       [=](const V& v, C& c) { c.steps_per_iteration = positive_int(v, 1 << 24); }},
      {"epochs", [=](const V& v, C& c) { c.epochs = positive_int(v, 10000); }},
      {"minibatches", [=](const V& v, C& c) { c.minibatches = positive_int(v, 1 << 24); }},
      {"gamma", [](const V& v, C& c) { c.gamma = number_in_range(v, 0, 1); }},
      {"gae_lambda", [](const V& v, C& c) { c.gae_lambda = number_in_range(v, 0, 1); }},
      {"clip", [](const V& v, C& c) { c.clip = number_in_range(v, 0, 1, true); }},
      {"value_clip", [](const V& v, C& c) { c.value_clip = v.as_double(); }},
      {"policy_lr", [](const V& v, C& c) { c.policy_lr = number_in_range(v, 0, 1, true); }},
      {"value_lr", [](const V& v, C& c) { c.value_lr = number_in_range(v, 0, 1, true); }},
      {"anneal_lr", [](const V& v, C& c) { c.anneal_lr = v.as_bool(); }},
      {"hidden",
       [=](const V& v, C& c) {
         const ConfigNode list = v.as_sequence();
         c.hidden.clear();
         if (list.size() > 16) v.fail("expected at most 16 hidden layers");
         for (size_t i = 0; i < list.size(); ++i)
           c.hidden.push_back(positive_int(list[i], 1 << 14));
       }},
      {"activation",
       [](const V& v, C& c) {
         try {
           c.activation = nn::activation_from_string(v.as_string());
         } catch (const InputError& e) {
           v.fail(e.what());
         }
       }},
      {"initial_log_std",
       [](const V& v, C& c) { c.initial_log_std = number_in_range(v, -20, 5); }},
      {"entropy_coeff", [](const V& v, C& c) { c.entropy_coeff = number_in_range(v, 0, 1e6); }},
      {"reward_clip", [](const V& v, C& c) { c.reward_clip = number_in_range(v, 0, 1e30, true); }},
      {"reward_normalization", [](const V& v, C& c) { c.reward_normalization = v.as_bool(); }},
      {"observation_clip",
       [](const V& v, C& c) { c.observation_clip = number_in_range(v, 0, 1e30, true); }},
      {"max_grad_norm", [](const V& v, C& c) { c.max_grad_norm = v.as_double(); }},
      {"regularizer",
       [](const V& v, C& c) {
         c.regularizer = read_regularizer(v, {Regularizer::kSgld, Regularizer::kConvex});
       }},
      {"kappa", [](const V& v, C& c) { c.kappa = number_in_range(v, 0, 1e6); }},
      {"robust_eps", [](const V& v, C& c) { c.robust_eps = number_in_range(v, 0, 1e3); }},
      {"robust_eps_ramp",
       [](const V& v, C& c) { c.robust_eps_ramp = number_in_range(v, 0, 1); }},
      {"sgld_steps", [=](const V& v, C& c) { c.sgld_steps = positive_int(v, 10000); }},
      {"sgld_beta", [](const V& v, C& c) { c.sgld_beta = number_in_range(v, 0, 1e6); }},
      {"convex_inner",
       [](const V& v, C& c) {
         c.convex_inner = one_of<bounds::Method>(
             v, {{"crown-ibp", bounds::Method::kCrownIbp}, {"crown", bounds::Method::kCrown}});
       }},
      {"robust_detach_log_std",
       [](const V& v, C& c) { c.robust_detach_log_std = v.as_bool(); }},
  }};
  return table;
}

void PpoConfig::check(const ConfigNode& node) const {
  if (steps_per_iteration < minibatches) {
    node["minibatches"].fail("expected at most steps_per_iteration (" +
                             std::to_string(steps_per_iteration) + ") minibatches");
  }
}

PpoConfig PpoConfig::from_config(const ConfigNode& node) {
  PpoConfig c;
  ppo_keys().read(node, c);
  c.check(node);
  return c;
}

Matrix GaussianPolicy::sample(const Matrix& obs, Rng& rng, Matrix* log_prob) const {
  const Matrix mu = mean.predict(obs);
  const Matrix ls =
      Eigen::Map<const Matrix>(log_std.data(), 1, static_cast<Eigen::Index>(log_std.size()));
  Matrix actions = nn::gaussian_sample(mu, ls, rng);
  if (log_prob != nullptr) {
    Tape<float> t(false);
    *log_prob = nn::gaussian_log_prob(t.constant(mu), t.constant(ls), t.constant(actions)).value();
  }
  return actions;
}

Matrix GaussianPolicy::mode(const Matrix& obs, Matrix* log_prob) const {
  Matrix mu = mean.predict(obs);
  if (log_prob != nullptr) {
    const Matrix ls =
        Eigen::Map<const Matrix>(log_std.data(), 1, static_cast<Eigen::Index>(log_std.size()));
    Tape<float> t(false);
    *log_prob = nn::gaussian_log_prob(t.constant(mu), t.constant(ls), t.constant(mu)).value();
  }
  return mu;
}

namespace {

nn::AdamOptions adam(double lr, double max_grad_norm) {
  nn::AdamOptions o;
  o.learning_rate = static_cast<float>(lr);
  o.max_grad_norm = static_cast<float>(max_grad_norm);
  return o;
}

}  // namespace

PpoLearner::PpoLearner(int observation_size, int action_size, const PpoConfig& config,
                       uint64_t seed)
    : config_(config),
      rng_(seed),
      policy_{nn::Network::mlp(observation_size, config.hidden, action_size, config.activation,
                               nn::Activation::kIdentity),
              std::vector<float>(static_cast<size_t>(action_size),
                                 static_cast<float>(config.initial_log_std))},
      value_(nn::Network::mlp(observation_size, config.hidden, 1, config.activation,
                              nn::Activation::kIdentity)),
      policy_opt_(policy_.mean.layout().total, adam(config.policy_lr, config.max_grad_norm)),
      log_std_opt_(static_cast<size_t>(action_size), adam(config.policy_lr, config.max_grad_norm)),
      value_opt_(value_.layout().total, adam(config.value_lr, config.max_grad_norm)) {
  // The reference's initialization: orthogonal, gain sqrt(2) inside; small policy outputs.
  Rng init = rng_.split(1);
  policy_.mean.initialize_orthogonal(init, std::sqrt(2.0), 0.01);
  value_.initialize_orthogonal(init, std::sqrt(2.0), 1.0);
}

void PpoLearner::restore(const GaussianPolicy& policy, const nn::Network& value) {
  if (!(policy.mean.layout() == policy_.mean.layout()) ||
      policy.log_std.size() != policy_.log_std.size() || !(value.layout() == value_.layout())) {
    throw InputError("ppo: the restored networks do not match the configured shapes");
  }
  policy_ = policy;
  value_ = value;
}

Var<float> sa_regularizer(Tape<float>& t, const GaussianPolicy& policy, const Matrix& obs,
                          Var<float> mu, Var<float> log_std, double eps, Regularizer which,
                          double beta, const PpoConfig& c, Rng& rng, std::vector<float>* grad) {
  if (log_std.value().rows() != 1 || log_std.value().cols() != policy.mean.output_size())
    throw std::invalid_argument("sa_regularizer: log_std must be 1 x action size");
  const float clip = static_cast<float>(c.observation_clip);
  if (which == Regularizer::kSgld) {
    attacks::SgldOptions o;
    o.steps = c.sgld_steps;
    o.beta = c.sgld_beta;
    // mu is the mean at obs by the arithmetic the objective uses (InputGradient and the tape
    // agree bit for bit), so the divergence's gradient there is exactly 0.
    o.zero_gradient_at_center = true;
    const Matrix adv = attacks::maximize_in_ball(
        obs, eps, attacks::gaussian_mean_divergence(policy.mean, mu.value(), policy.log_std), o,
        rng, std::make_pair(-clip, clip));
    Var<float> d = policy.mean.forward(t, t.constant(adv), grad) - t.constant(mu.value());
    return nn::mean(nn::row_sum(nn::square(d) / nn::exp(log_std * 2.0f)));
  }
  const bounds::InputBox<float> box =
      bounds::linf_box<float>(obs, static_cast<float>(eps), std::make_pair(-clip, clip));
  const bounds::OutputBounds<float> b = bounds::mixed_bounds(
      t, policy.mean, box, static_cast<float>(beta), c.convex_inner, nullptr, grad);
  // gaussian_kl_upper_bound has the KL's 1/2; the reference's regularizer does not.
  return nn::mean(bounds::gaussian_kl_upper_bound(b, mu, log_std)) * 2.0f;
}

double PpoLearner::regularizer_value(const Matrix& states, double eps, Regularizer which,
                                     double beta) {
  if (which == Regularizer::kNone || eps <= 0) return 0;
  Tape<float> t(false);
  Var<float> mu = t.constant(policy_.mean.predict(states));
  Var<float> ls = t.constant(Eigen::Map<const Matrix>(
      policy_.log_std.data(), 1, static_cast<Eigen::Index>(policy_.log_std.size())));
  return sa_regularizer(t, policy_, states, mu, ls, eps, which, beta, config_, rng_, nullptr)
      .value()(0, 0);
}

PpoStats PpoLearner::update(const PpoBatch& batch, double progress, double progress_step) {
  const Eigen::Index n = batch.observations.rows();
  if (n < config_.minibatches || batch.actions.rows() != n || batch.advantages.rows() != n ||
      batch.returns.rows() != n || batch.log_probs.rows() != n || batch.values.rows() != n) {
    throw std::invalid_argument("ppo: inconsistent batch");
  }
  const double scale = config_.anneal_lr ? std::max(0.0, 1.0 - progress) : 1.0;
  policy_opt_.options().learning_rate = static_cast<float>(config_.policy_lr * scale);
  log_std_opt_.options().learning_rate = static_cast<float>(config_.policy_lr * scale);
  value_opt_.options().learning_rate = static_cast<float>(config_.value_lr * scale);

  // Advantages normalized over the whole batch.
  Matrix adv = batch.advantages;
  const float mean = adv.mean();
  const float stdev = std::sqrt((adv.array() - mean).square().mean());
  adv = (adv.array() - mean) / (stdev + 1e-8f);
  if (batch.advantage_bonus.size() > 0) {
    if (batch.advantage_bonus.rows() != n) throw std::invalid_argument("ppo: inconsistent bonus");
    adv += batch.advantage_bonus;
  }

  std::vector<int> index(static_cast<size_t>(n));
  std::iota(index.begin(), index.end(), 0);
  PpoStats stats;
  int updates = 0;
  const size_t minibatch = static_cast<size_t>(n) / static_cast<size_t>(config_.minibatches);
  std::vector<float> g_policy(policy_.mean.layout().total), g_log_std(policy_.log_std.size()),
      g_value(value_.layout().total);
  const int total_updates = config_.epochs * config_.minibatches;
  int reg_terms = 0;
  for (int epoch = 0; epoch < config_.epochs; ++epoch) {
    shuffle(index, rng_);
    for (int mb = 0; mb < config_.minibatches; ++mb) {
      const size_t begin = static_cast<size_t>(mb) * minibatch, end = begin + minibatch;
      const Matrix obs = rows_of(batch.observations, index, begin, end);
      const Matrix old_lp = rows_of(batch.log_probs, index, begin, end);
      const Matrix a = rows_of(adv, index, begin, end);
      std::fill(g_policy.begin(), g_policy.end(), 0.0f);
      std::fill(g_log_std.begin(), g_log_std.end(), 0.0f);
      std::fill(g_value.begin(), g_value.end(), 0.0f);
      {
        Tape<float> t;
        Var<float> mu = policy_.mean.forward(t, t.constant(obs), &g_policy);
        Var<float> ls =
            t.parameter(policy_.log_std.data(), 1,
                        static_cast<Eigen::Index>(policy_.log_std.size()), g_log_std.data());
        Var<float> lp =
            nn::gaussian_log_prob(mu, ls, t.constant(rows_of(batch.actions, index, begin, end)));
        Var<float> entropy = nn::gaussian_entropy(ls);
        Var<float> loss =
            nn::ppo_clipped_surrogate(lp, old_lp, a, static_cast<float>(config_.clip)) -
            entropy * static_cast<float>(config_.entropy_coeff);
        if (config_.regularizer != Regularizer::kNone) {
          // eps (and the convex bound's IBP weight) ramp per minibatch.
          const double p = progress + progress_step * (updates + 1) / total_updates;
          const double ramp = config_.robust_ramp(p);
          const double eps = config_.robust_eps * ramp;
          stats.robust_eps = eps;
          if (eps > 0) {
            const auto start = std::chrono::steady_clock::now();
            Var<float> reg = sa_regularizer(
                t, policy_, obs, mu, config_.robust_detach_log_std ? t.constant(ls.value()) : ls,
                eps, config_.regularizer, ramp, config_, rng_, &g_policy);
            loss = loss + reg * static_cast<float>(config_.kappa);
            t.backward(loss);
            stats.regularizer_seconds +=
                std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            stats.regularizer += reg.value()(0, 0);
            ++reg_terms;
          } else {
            t.backward(loss);
          }
        } else {
          t.backward(loss);
        }
        const Matrix ratio = (lp.value() - old_lp).array().exp();
        stats.policy_loss += loss.value()(0, 0);
        stats.entropy += entropy.value()(0, 0);
        stats.approx_kl += (old_lp - lp.value()).mean();
        stats.clip_fraction +=
            ((ratio.array() - 1.0f).abs() > static_cast<float>(config_.clip)).cast<float>().mean();
      }
      policy_opt_.step(policy_.mean.parameters(), g_policy);
      log_std_opt_.step(policy_.log_std, g_log_std);
      {
        Tape<float> t;
        Var<float> v = value_.forward(t, t.constant(obs), &g_value);
        const Matrix ret = rows_of(batch.returns, index, begin, end);
        Var<float> loss = config_.value_clip > 0
                              ? nn::clipped_value_loss(v, rows_of(batch.values, index, begin, end),
                                                       ret, static_cast<float>(config_.value_clip))
                              : nn::mse_loss(v, ret);
        t.backward(loss);
        stats.value_loss += loss.value()(0, 0);
      }
      value_opt_.step(value_.parameters(), g_value);
      ++updates;
    }
  }
  stats.policy_loss /= updates;
  stats.value_loss /= updates;
  stats.entropy /= updates;
  stats.approx_kl /= updates;
  stats.clip_fraction /= updates;
  if (reg_terms > 0) stats.regularizer /= reg_terms;
  return stats;
}

PpoBatch make_ppo_batch(const std::vector<const StepChunk*>& chunks, double gamma, double lambda,
                        double reward_clip) {
  if (chunks.empty()) throw std::invalid_argument("make_ppo_batch: no chunks");
  const int envs = chunks.front()->envs;
  int steps = 0;
  for (const StepChunk* c : chunks) {
    if (c->envs != envs)
      throw std::invalid_argument("make_ppo_batch: chunks of different env counts");
    steps += c->steps;
  }
  GaeInput gae;
  gae.rewards.resize(steps, envs);
  gae.values.resize(steps, envs);
  gae.final_values.resize(steps, envs);
  gae.terminated.assign(static_cast<size_t>(steps), std::vector<uint8_t>(envs, 0));
  gae.truncated = gae.terminated;
  PpoBatch batch;
  const Eigen::Index rows = static_cast<Eigen::Index>(steps) * envs;
  batch.observations.resize(rows, chunks.front()->observations.cols());
  batch.actions.resize(rows, chunks.front()->actions.cols());
  batch.log_probs.resize(rows, 1);
  batch.values.resize(rows, 1);
  Eigen::Index row = 0;
  int t0 = 0;
  for (const StepChunk* c : chunks) {
    const Eigen::Index n = static_cast<Eigen::Index>(c->steps) * envs;
    batch.observations.middleRows(row, n) = c->observations;
    batch.actions.middleRows(row, n) = c->actions;
    batch.log_probs.middleRows(row, n) = c->log_probs;
    batch.values.middleRows(row, n) = c->values;
    for (int t = 0; t < c->steps; ++t) {
      for (int i = 0; i < envs; ++i) {
        const Eigen::Index r = t * envs + i;
        gae.rewards(t0 + t, i) =
            std::clamp(static_cast<double>(c->rewards(r, 0)), -reward_clip, reward_clip);
        gae.values(t0 + t, i) = c->values(r, 0);
        gae.final_values(t0 + t, i) = c->final_values(r, 0);
        gae.terminated[t0 + t][i] = c->terminated[r];
        gae.truncated[t0 + t][i] = c->truncated[r];
      }
    }
    row += n;
    t0 += c->steps;
  }
  gae.last_values = chunks.back()->last_values.col(0).cast<double>();
  const GaeOutput out = compute_gae(gae, gamma, lambda);
  batch.advantages.resize(rows, 1);
  batch.returns.resize(rows, 1);
  for (int t = 0; t < steps; ++t) {
    for (int i = 0; i < envs; ++i) {
      batch.advantages(t * envs + i, 0) = static_cast<float>(out.advantages(t, i));
      batch.returns(t * envs + i, 0) = static_cast<float>(out.returns(t, i));
    }
  }
  return batch;
}

RewardScaler::RewardScaler(double gamma) : gamma_(gamma) {}

void RewardScaler::forget(uint64_t group) {
  returns_.erase(returns_.lower_bound({group, std::numeric_limits<int>::min()}),
                 returns_.lower_bound({group + 1, std::numeric_limits<int>::min()}));
}

void RewardScaler::apply(uint64_t group, StepChunk& chunk) {
  for (int t = 0; t < chunk.steps; ++t) {
    for (int i = 0; i < chunk.envs; ++i) {
      const Eigen::Index r = static_cast<Eigen::Index>(t) * chunk.envs + i;
      double& g = returns_[{group, i}];
      g = gamma_ * g + chunk.rewards(r, 0);
      const float x = static_cast<float>(g);
      stats_.push(&x);
      chunk.rewards(r, 0) = static_cast<float>(chunk.rewards(r, 0) / (stats_.std(0) + 1e-8));
      if (chunk.terminated[static_cast<size_t>(r)] || chunk.truncated[static_cast<size_t>(r)])
        g = 0;
    }
  }
}

RewardScaler::State RewardScaler::state() const {
  State s;
  s.count = stats_.count();
  s.mean = stats_.count() > 0 ? stats_.mean()[0] : 0.0;
  s.m2 = stats_.count() > 0 ? stats_.m2()[0] : 0.0;
  s.returns.assign(returns_.begin(), returns_.end());
  return s;
}

void RewardScaler::restore(const State& s) {
  stats_.restore(s.count, {s.mean}, {s.m2});
  returns_.clear();
  for (const auto& [key, g] : s.returns) returns_[key] = g;
}

PpoBatch learner_batch(std::vector<StepChunk>& chunks, uint64_t group,
                       nn::ObservationFilter& filter, RewardScaler& scaler,
                       const PpoConfig& config) {
  std::vector<const StepChunk*> pointers;
  for (StepChunk& c : chunks) {
    filter.apply(c.raw_observations);
    if (config.reward_normalization) scaler.apply(group, c);
    pointers.push_back(&c);
  }
  return make_ppo_batch(pointers, config.gamma, config.gae_lambda, config.reward_clip);
}

PpoBatch concatenate(const std::vector<PpoBatch>& batches) {
  if (batches.size() == 1) return batches.front();
  PpoBatch out;
  out.observations = stack_rows(batches, &PpoBatch::observations);
  out.actions = stack_rows(batches, &PpoBatch::actions);
  out.log_probs = stack_rows(batches, &PpoBatch::log_probs);
  out.values = stack_rows(batches, &PpoBatch::values);
  out.advantages = stack_rows(batches, &PpoBatch::advantages);
  out.returns = stack_rows(batches, &PpoBatch::returns);
  return out;
}

}  // namespace sa_rl::algorithms
