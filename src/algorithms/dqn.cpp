#include "sa_rl/algorithms/dqn.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "sa_rl/algorithms/off_policy_keys.h"
#include "sa_rl/algorithms/prioritized_replay.h"
#include "sa_rl/attacks/ball_search.h"
#include "sa_rl/bounds/certificates.h"
#include "sa_rl/common/error.h"
#include "sa_rl/nn/losses.h"

namespace sa_rl::algorithms {

using nn::Matrix;
using nn::Tape;
using nn::Var;

DqnConfig::DqnConfig() {
  batch_size = 32;
  replay_capacity = 100000;
  warmup_steps = 5000;
  total_steps = 5000000;
  publish_every = 1000;
  eval_every = 100000;
  eval_episodes = 10;
  kappa = 0.005;
  eps_start_steps = 1250000;
  eps_ramp_steps = 3330000;
}

DqnConfig DqnConfig::from_config(const ConfigNode& node) {
  using C = DqnConfig;
  using V = ConfigNode;
  static const KeyTable<DqnConfig> table = KeyTable<DqnConfig>{{
      {"conv_channels", [](const V& v, C& c) { c.conv_channels = int_in_range(v, 1, 1024); }},
      {"kernel", [](const V& v, C& c) { c.kernel = int_in_range(v, 1, 9); }},
      {"hidden", [](const V& v, C& c) { c.hidden = int_in_range(v, 1, 1 << 14); }},
      {"dueling", [](const V& v, C& c) { c.dueling = v.as_bool(); }},
      {"double_dqn", [](const V& v, C& c) { c.double_dqn = v.as_bool(); }},
      {"lr", [](const V& v, C& c) { c.lr = number_in_range(v, 0, 1, true); }},
      {"adam_eps", [](const V& v, C& c) { c.adam_eps = number_in_range(v, 0, 1, true); }},
      {"huber_delta",
       [](const V& v, C& c) { c.huber_delta = number_in_range(v, 0, 1e6, true); }},
      {"target_update",
       [](const V& v, C& c) { c.target_update = int64_in_range(v, 1, kMaxConfigSteps); }},
      {"epsilon_start", [](const V& v, C& c) { c.epsilon_start = number_in_range(v, 0, 1); }},
      {"epsilon_end", [](const V& v, C& c) { c.epsilon_end = number_in_range(v, 0, 1); }},
      {"epsilon_final", [](const V& v, C& c) { c.epsilon_final = number_in_range(v, 0, 1); }},
      {"epsilon_decay_steps",
       [](const V& v, C& c) { c.epsilon_decay_steps = int64_in_range(v, 0, kMaxConfigSteps); }},
      {"prioritized", [](const V& v, C& c) { c.prioritized = v.as_bool(); }},
      {"per_alpha", [](const V& v, C& c) { c.per_alpha = number_in_range(v, 0, 10); }},
      {"per_beta", [](const V& v, C& c) { c.per_beta = number_in_range(v, 0, 1); }},
      {"per_eps", [](const V& v, C& c) { c.per_eps = number_in_range(v, 0, 1, true); }},
      {"regularizer",
       [](const V& v, C& c) {
         c.regularizer = read_regularizer(v, {Regularizer::kConvex, Regularizer::kPgd});
       }},
      {"robust_eps", [](const V& v, C& c) { c.robust_eps = number_in_range(v, 0, 1); }},
      {"hinge_c", [](const V& v, C& c) { c.hinge_c = number_in_range(v, 0, 1e6); }},
      {"pgd_steps", [](const V& v, C& c) { c.pgd_steps = int_in_range(v, 1, 1000); }},
      {"pgd_hinge",
       [](const V& v, C& c) {
         c.pgd_hinge = one_of<PgdHinge>(
             v, {{"batch_sum", PgdHinge::kBatchSum}, {"per_sample", PgdHinge::kPerSample}});
       }},
      {"adv_train_ratio", [](const V& v, C& c) { c.adv_train_ratio = number_in_range(v, 0, 1); }},
      {"adv_train_steps", [](const V& v, C& c) { c.adv_train_steps = int_in_range(v, 1, 1000); }},
      {"update_threads", [](const V& v, C& c) { c.update_threads = int_in_range(v, 1, 64); }},
  }}.with(off_policy_keys());
  DqnConfig c;
  table.read(node, c);
  check_regularized_has_eps(node, c);
  if (c.adv_train_ratio > 0 && !(c.robust_eps > 0)) {
    node["adv_train_ratio"].fail("adversarial training needs robust_eps > 0");
  }
  if (c.adv_train_ratio > 0 && c.regularizer != Regularizer::kNone) {
    node["adv_train_ratio"].fail("the adversarial-training baseline has no regularizer");
  }
  return c;
}

double DqnConfig::epsilon_at(int64_t t) const {
  if (t <= warmup_steps) return epsilon_start;
  const int64_t decay_end = warmup_steps + epsilon_decay_steps;
  if (t < decay_end) {
    const double f = static_cast<double>(t - warmup_steps) / epsilon_decay_steps;
    return epsilon_start + f * (epsilon_end - epsilon_start);
  }
  if (t >= total_steps || total_steps <= decay_end)
    return t >= total_steps ? epsilon_final : epsilon_end;
  const double f = static_cast<double>(t - decay_end) / (total_steps - decay_end);
  return epsilon_end + f * (epsilon_final - epsilon_end);
}

double DqnConfig::eps_at(int64_t t) const {
  if (regularizer == Regularizer::kNone && adv_train_ratio == 0) return 0;
  if (t <= eps_start_steps) return 0;
  if (eps_ramp_steps == 0) return robust_eps;
  const double t0 = static_cast<double>(eps_start_steps);
  const double t1 = t0 + static_cast<double>(eps_ramp_steps);
  if (t >= t1) return robust_eps;
  // CROWN-IBP's smoothed schedule: mid-point 0.25, exponent 4, the polynomial's slope at the
  // mid-point equal to the linear part's.
  const double mid = t0 + std::floor(eps_ramp_steps * 0.25);
  const double exponent = 4;
  const double k = std::pow(mid - t0, exponent - 1);
  const double alpha = robust_eps / ((t1 - mid) * exponent * k + (mid - t0) * k);
  const double mid_value = alpha * std::pow(mid - t0, exponent);
  if (t > mid) return mid_value + (t - mid) * (robust_eps - mid_value) / (t1 - mid);
  return alpha * std::pow(t - t0, exponent);
}

double DqnConfig::ibp_weight_at(int64_t t) const {
  return robust_eps > 0 ? std::min(1.0, eps_at(t) / robust_eps) : 1.0;
}

double DqnConfig::beta_at(int64_t t) const {
  return per_beta_at(per_beta, warmup_steps, total_steps, t);
}

namespace {

nn::Network finish_q_network(nn::Network net, int actions, const DqnConfig& config, Rng& rng) {
  net.dense(config.dueling ? 2 * config.hidden : config.hidden, nn::Activation::kRelu)
      .dense(actions, nn::Activation::kIdentity);
  net.initialize_uniform(rng);  // PyTorch's default, as the reference
  return net;
}

}  // namespace

nn::Network make_q_network(const envs::ImageShape& shape, int actions, const DqnConfig& config,
                           Rng& rng) {
  if (!shape.is_image() || actions < 2) {
    throw InputError("make_q_network: needs an image observation and at least 2 actions");
  }
  nn::Network net(shape.channels, shape.height, shape.width);
  net.conv2d(config.conv_channels, config.kernel, 1, 0, nn::Activation::kRelu).flatten();
  return finish_q_network(std::move(net), actions, config, rng);
}

nn::Network make_q_network(int observation_size, int actions, const DqnConfig& config, Rng& rng) {
  if (observation_size < 1 || actions < 2) {
    throw InputError("make_q_network: needs observations and at least 2 actions");
  }
  nn::Network net(observation_size);
  net.dense(config.hidden, nn::Activation::kRelu);
  return finish_q_network(std::move(net), actions, config, rng);
}

DuelingHead::DuelingHead(const nn::Network& net) {
  const auto& tensors = net.layout().tensors;
  const nn::LayerSpec& last = net.layers().back();
  if (tensors.size() < 2 || last.type != nn::LayerType::kDense || last.in % 2 != 0) {
    throw std::invalid_argument("DuelingHead: the last layer must be dense over 2 x hidden inputs");
  }
  weight_offset_ = tensors[tensors.size() - 2].offset;
  bias_offset_ = tensors.back().offset;
  body_ = weight_offset_;
  hidden_ = last.in / 2;
  actions_ = last.out;
}

// pack and pull_back differ only in the value stream's scale: pack takes the mean over actions
// (a left inverse of unpack), pull_back the sum (unpack's transpose); both centre the advantages.
void DuelingHead::split(const std::vector<float>& p, std::vector<float>& out,
                        float value_scale) const {
  out.assign(size(), 0.0f);
  std::copy(p.begin(), p.begin() + static_cast<long>(body_), out.begin());
  float* wv = &out[body_];
  float* bv = wv + hidden_;
  float* wa = bv + 1;
  float* ba = wa + actions_ * hidden_;
  const int in = 2 * hidden_;
  const float inv_n = 1.0f / static_cast<float>(actions_);
  for (int j = 0; j < hidden_; ++j) {
    float value = 0, adv = 0;
    for (int a = 0; a < actions_; ++a) {
      value += p[weight_offset_ + a * in + j];
      adv += p[weight_offset_ + a * in + hidden_ + j];
    }
    wv[j] = value * value_scale;
    for (int a = 0; a < actions_; ++a) {
      wa[a * hidden_ + j] = p[weight_offset_ + a * in + hidden_ + j] - adv * inv_n;
    }
  }
  float bias_sum = 0;
  for (int a = 0; a < actions_; ++a) bias_sum += p[bias_offset_ + a];
  *bv = bias_sum * value_scale;
  for (int a = 0; a < actions_; ++a) ba[a] = p[bias_offset_ + a] - bias_sum * inv_n;
}

void DuelingHead::pack(const nn::Network& net, std::vector<float>& train) const {
  split(net.parameters(), train, 1.0f / static_cast<float>(actions_));
}

void DuelingHead::unpack(const std::vector<float>& train, nn::Network& net) const {
  std::vector<float>& p = net.parameters();
  std::copy(train.begin(), train.begin() + static_cast<long>(body_), p.begin());
  const float* wv = &train[body_];
  const float* bv = wv + hidden_;
  const float* wa = bv + 1;
  const float* ba = wa + actions_ * hidden_;
  const int in = 2 * hidden_;
  const float inv_n = 1.0f / static_cast<float>(actions_);
  for (int j = 0; j < hidden_; ++j) {
    float adv = 0;
    for (int a = 0; a < actions_; ++a) adv += wa[a * hidden_ + j];
    adv *= inv_n;
    for (int a = 0; a < actions_; ++a) {
      p[weight_offset_ + a * in + j] = wv[j];
      p[weight_offset_ + a * in + hidden_ + j] = wa[a * hidden_ + j] - adv;
    }
  }
  float bias_mean = 0;
  for (int a = 0; a < actions_; ++a) bias_mean += ba[a];
  bias_mean *= inv_n;
  for (int a = 0; a < actions_; ++a) p[bias_offset_ + a] = *bv + ba[a] - bias_mean;
}

void DuelingHead::pull_back(const std::vector<float>& g, std::vector<float>& out) const {
  split(g, out, 1.0f);
}

std::vector<int> greedy_actions(const nn::Network& q, const Matrix& states) {
  return argmax_rows(q.predict(states));
}

Matrix dqn_targets(const nn::Network& q, const nn::Network& target, const TransitionBatch& b,
                   double gamma, bool double_dqn) {
  const Matrix next = target.predict(b.next_states);
  Matrix best(next.rows(), 1);
  if (double_dqn) {
    const std::vector<int> a = greedy_actions(q, b.next_states);
    for (Eigen::Index i = 0; i < next.rows(); ++i) best(i, 0) = next(i, a[i]);
  } else {
    best = next.rowwise().maxCoeff();
  }
  return b.rewards.array() + static_cast<float>(gamma) * (1.0f - b.done.array()) * best.array();
}

namespace {

// mean_i w_i max(v_i, -c): each sample's hinge, as the convex regularizer weighs it.
Var<float> weighted_hinge_mean(Tape<float>& t, const Var<float>& values, const Matrix& w, float c) {
  const Eigen::Index n = values.value().rows();
  return nn::mean(nn::maximum(values, t.constant(Matrix::Constant(n, 1, -c))) * t.constant(w));
}

// The greedy margins at the PGD search's states, the regularizer's either hinge takes.
Var<float> pgd_margins(Tape<float>& t, const nn::Network& q, const Matrix& states,
                       const std::vector<int>& greedy, const DqnConfig& config, Rng& rng,
                       std::vector<float>* grad) {
  return greedy_margins(t, q, sa_dqn_pgd_states(q, states, greedy, config, rng), greedy, grad);
}

}  // namespace

Var<float> sa_dqn_regularizer(Tape<float>& t, const nn::Network& q, const Matrix& states,
                              const std::vector<int>& greedy, const Matrix& weights, double eps,
                              double ibp_weight, const DqnConfig& config, Rng& rng,
                              std::vector<float>* grad) {
  const Eigen::Index n = states.rows();
  const Matrix w = weights.size() == 0 ? Matrix::Ones(n, 1) : weights;
  const float c = static_cast<float>(config.hinge_c);
  if (config.regularizer == DqnConfig::Regularizer::kConvex) {
    // Rows e_j - e_y: upper bounds of Q_j - Q_y, i.e. minus the lower bounds of the margins.
    Matrix spec_matrix = Matrix::Zero(n * (q.output_size() - 1), q.output_size());
    for (Eigen::Index i = 0; i < n; ++i) {
      Eigen::Index row = i * (q.output_size() - 1);
      for (int j = 0; j < q.output_size(); ++j) {
        if (j == greedy[i]) continue;
        spec_matrix(row, j) = 1;
        spec_matrix(row, greedy[i]) = -1;
        ++row;
      }
    }
    const auto spec =
        bounds::Specification<float>::per_sample_rows(std::move(spec_matrix), q.output_size() - 1);
    const auto box = bounds::linf_box(states, static_cast<float>(eps),
                                      std::make_optional(std::make_pair(0.0f, 1.0f)));
    const bounds::OutputBounds<float> b = bounds::mixed_bounds(
        t, q, box, static_cast<float>(ibp_weight), config.convex_inner, &spec, grad);
    return weighted_hinge_mean(t, nn::row_max(b.upper), w, c);
  }
  if (config.regularizer == DqnConfig::Regularizer::kPgd) {
    Var<float> margins = pgd_margins(t, q, states, greedy, config, rng, grad);
    if (config.pgd_hinge == DqnConfig::PgdHinge::kPerSample)
      return weighted_hinge_mean(t, margins, w, c);
    return nn::maximum(nn::sum(margins), t.constant(Matrix::Constant(1, 1, -c))) * w.mean();
  }
  return t.constant(Matrix::Zero(1, 1));
}

Matrix sa_dqn_pgd_states(const nn::Network& q, const Matrix& states, const std::vector<int>& greedy,
                         const DqnConfig& config, Rng& rng) {
  const attacks::SgldOptions pgd = attacks::SgldOptions::pgd(config.pgd_steps);
  return attacks::maximize_in_ball(states, config.robust_eps, attacks::greedy_margin(q, greedy),
                                   pgd, rng, std::make_pair(0.0f, 1.0f));
}

Var<float> greedy_margins(Tape<float>& t, const nn::Network& q, const Matrix& states,
                          const std::vector<int>& greedy, std::vector<float>* grad) {
  Matrix mask = Matrix::Zero(states.rows(), q.output_size());
  for (Eigen::Index i = 0; i < states.rows(); ++i) mask(i, greedy[i]) = -1e30f;
  Var<float> values = q.forward(t, t.constant(states), grad);
  return nn::row_max(values + t.constant(mask)) - nn::gather(values, greedy);
}

DqnLearner::DqnLearner(const envs::ImageShape& shape, int observation_size, int actions,
                       const DqnConfig& config, uint64_t seed)
    : config_(config),
      rng_(seed),
      q_(shape.is_image() ? make_q_network(shape, actions, config, rng_)
                          : make_q_network(observation_size, actions, config, rng_)),
      target_(q_),
      opt_(1, nn::AdamOptions{}) {
  if (config_.dueling) {
    head_ = DuelingHead(q_);
    // The streams' own PyTorch-default initialization: fan-in `hidden`.
    head_.pack(q_, train_);
    const float bound = 1.0f / std::sqrt(static_cast<float>(config_.hidden));
    for (size_t i = q_.layout().tensors[q_.layout().tensors.size() - 2].offset; i < train_.size();
         ++i) {
      train_[i] = static_cast<float>(rng_.uniform(-bound, bound));
    }
    head_.unpack(train_, q_);
  } else {
    train_ = q_.parameters();
  }
  target_ = q_;
  nn::AdamOptions options;
  options.learning_rate = static_cast<float>(config_.lr);
  options.epsilon = static_cast<float>(config_.adam_eps);
  opt_ = nn::Adam(train_.size(), options);
  net_grad_.assign(q_.parameters().size(), 0.0f);
}

void DqnLearner::restore(const nn::Network& q, const nn::Network& target, int64_t updates) {
  if (!(q.layout() == q_.layout()) || !(target.layout() == q_.layout())) {
    throw InputError("DQN checkpoint: the Q networks do not match the configured shape");
  }
  q_ = q;
  target_ = target;
  if (config_.dueling) {
    head_.pack(q_, train_);
    head_.unpack(train_, q_);
  } else {
    train_ = q_.parameters();
  }
  updates_ = updates;
}

DqnStats DqnLearner::update(const TransitionBatch& batch, const Matrix& weights,
                            int64_t env_steps) {
  const Eigen::Index n = batch.states.rows();
  if (n == 0 || batch.actions.rows() != n || batch.actions.cols() != 1 ||
      batch.rewards.rows() != n || batch.next_states.rows() != n || batch.done.rows() != n ||
      batch.states.cols() != q_.input_size() ||
      (weights.size() != 0 && (weights.rows() != n || weights.cols() != 1))) {
    throw std::invalid_argument("DqnLearner::update: inconsistent batch");
  }
  std::vector<int> actions(static_cast<size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) {
    const float a = batch.actions(i, 0);
    if (!(a >= 0 && a < q_.output_size()) || a != std::floor(a)) {
      throw std::invalid_argument("DqnLearner::update: action " + std::to_string(a) +
                                  " is not an index of the " + std::to_string(q_.output_size()) +
                                  " actions");
    }
    actions[i] = static_cast<int>(a);
  }
  DqnStats stats;
  stats.priorities.resize(static_cast<size_t>(n));
  const double eps =
      config_.regularizer == DqnConfig::Regularizer::kNone ? 0.0 : config_.eps_at(env_steps);
  stats.robust_eps = eps;
  const int shards = static_cast<int>(std::min<Eigen::Index>(config_.update_threads, n));
  if (shards > 1 && (!pool_ || pool_->size() != shards))
    pool_ = std::make_unique<ThreadPool>(shards);
  shard_grads_.resize(static_cast<size_t>(shards));
  const float weight_mean = weights.size() == 0 ? 1.0f : weights.mean();
  const bool batch_sum_hinge = eps > 0 && config_.regularizer == DqnConfig::Regularizer::kPgd &&
                               config_.pgd_hinge == DqnConfig::PgdHinge::kBatchSum;
  // One shard's passes: rows [begin, begin + rows); its loss is its part of the batch mean.
  struct Shard {
    Tape<float> tape;
    Var<float> loss, margin_sum;
    double td_loss = 0, q_sum = 0, regularizer = 0;
    std::chrono::steady_clock::time_point regularizer_start;
  };
  std::vector<std::unique_ptr<Shard>> parts(static_cast<size_t>(shards));
  std::vector<Rng> rngs;
  if (shards > 1 && eps > 0) {  // the learner's stream stays on this thread
    for (int k = 0; k < shards; ++k) rngs.emplace_back(rng_.next_u64());
  }
  auto forward = [&](int k) {
    const Eigen::Index begin = n * k / shards, rows = n * (k + 1) / shards - begin;
    parts[k] = std::make_unique<Shard>();
    Shard& part = *parts[k];
    Tape<float>& t = part.tape;
    std::vector<float>& grad = shards == 1 ? net_grad_ : shard_grads_[k];
    grad.assign(q_.parameters().size(), 0.0f);
    TransitionBatch sub;
    const TransitionBatch* b = &batch;
    Matrix w = weights;
    std::vector<int> acts = actions;
    if (shards > 1) {
      sub.states = batch.states.middleRows(begin, rows);
      sub.rewards = batch.rewards.middleRows(begin, rows);
      sub.next_states = batch.next_states.middleRows(begin, rows);
      sub.done = batch.done.middleRows(begin, rows);
      if (weights.size() != 0) w = weights.middleRows(begin, rows);
      acts.assign(actions.begin() + begin, actions.begin() + begin + rows);
      b = &sub;
    }
    const Matrix target = dqn_targets(q_, target_, *b, config_.gamma, config_.double_dqn);
    Var<float> q = q_.forward(t, t.constant(b->states), &grad);
    const float delta = static_cast<float>(config_.huber_delta);
    Var<float> per_sample = nn::huber(nn::gather(q, acts) - t.constant(target), delta);
    const float share = static_cast<float>(rows) / static_cast<float>(n);
    part.loss = nn::dqn_loss(q, acts, target, w, delta);
    if (shards > 1) part.loss = part.loss * share;
    part.td_loss = part.loss.value()(0, 0);
    part.q_sum = q.value().sum();
    // The reference's priorities: importance weight x per-sample Huber loss + eps, before the
    // regularizer.
    for (Eigen::Index i = 0; i < rows; ++i) {
      const double wi = w.size() == 0 ? 1.0 : w(i, 0);
      stats.priorities[begin + i] = wi * per_sample.value()(i, 0) + config_.per_eps;
    }
    if (eps <= 0) return;
    part.regularizer_start = std::chrono::steady_clock::now();
    const std::vector<int> greedy = argmax_rows(q.value());
    Rng& rng = shards > 1 ? rngs[k] : rng_;
    if (batch_sum_hinge && shards > 1) {
      // The hinge is over the whole batch's margin sum: applied once every shard has its part.
      part.margin_sum = nn::sum(pgd_margins(t, q_, b->states, greedy, config_, rng, &grad));
      return;
    }
    Var<float> r = sa_dqn_regularizer(t, q_, b->states, greedy, w, eps,
                                      config_.ibp_weight_at(env_steps), config_, rng, &grad);
    if (shards > 1) r = r * share;
    part.regularizer = r.value()(0, 0);
    part.loss = part.loss + r * static_cast<float>(config_.kappa);
  };
  if (shards == 1) {
    forward(0);
    parts[0]->tape.backward(parts[0]->loss);
  } else {
    pool_->parallel_for(shards, forward);
    double regularizer = 0;
    bool hinge_active = false;
    if (batch_sum_hinge) {
      double sum = 0;
      for (const auto& part : parts) sum += part->margin_sum.value()(0, 0);
      hinge_active = sum > -config_.hinge_c;
      regularizer = std::max(sum, -config_.hinge_c) * weight_mean;
    }
    pool_->parallel_for(shards, [&](int k) {
      Shard& part = *parts[k];
      if (hinge_active) {
        part.loss = part.loss + part.margin_sum * static_cast<float>(config_.kappa * weight_mean);
      }
      part.tape.backward(part.loss);
    });
    std::copy(shard_grads_[0].begin(), shard_grads_[0].end(), net_grad_.begin());
    for (int k = 1; k < shards; ++k) {
      const std::vector<float>& g = shard_grads_[k];
      for (size_t i = 0; i < g.size(); ++i) net_grad_[i] += g[i];
    }
    if (batch_sum_hinge) parts[0]->regularizer = regularizer;
  }
  for (const auto& part : parts) {
    stats.td_loss += part->td_loss;
    stats.q_mean += part->q_sum;
    stats.regularizer += part->regularizer;
  }
  stats.q_mean /= static_cast<double>(n * q_.output_size());
  if (eps > 0) {
    // From the first shard's regularizer to the end of the backward passes (with shards, the
    // TD passes of the others run beside it).
    auto first = parts[0]->regularizer_start;
    for (const auto& part : parts) first = std::min(first, part->regularizer_start);
    stats.regularizer_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - first).count();
  }
  if (config_.dueling) {
    head_.pull_back(net_grad_, train_grad_);
    opt_.step(train_, train_grad_);
    head_.unpack(train_, q_);
  } else {
    train_grad_ = net_grad_;
    opt_.step(train_, train_grad_);
    q_.set_parameters(train_);
  }
  ++updates_;
  if (updates_ % config_.target_update == 0) target_ = q_;
  return stats;
}

}  // namespace sa_rl::algorithms
