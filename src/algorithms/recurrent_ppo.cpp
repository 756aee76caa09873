#include "sa_rl/algorithms/recurrent_ppo.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <functional>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>

#include "sa_rl/attacks/ball_search.h"
#include "sa_rl/common/error.h"
#include "sa_rl/nn/distributions.h"

namespace sa_rl::algorithms {

using nn::LstmState;
using nn::LstmVars;
using nn::Matrix;
using nn::RecurrentNetwork;
using nn::Tape;
using nn::Var;

Sequences::Sequences(const std::vector<int>& stream_of_row,
                     const std::vector<uint8_t>& episode_start) {
  if (stream_of_row.size() != episode_start.size())
    throw std::invalid_argument("sequences: a stream and an episode-start flag per row expected");
  rows_ = static_cast<int>(stream_of_row.size());
  std::vector<std::vector<int>> members;  // each sequence's rows in time order
  std::map<int, size_t> open;             // stream -> its sequence being extended
  for (int r = 0; r < rows_; ++r) {
    const int stream = stream_of_row[static_cast<size_t>(r)];
    if (stream < 0) throw std::invalid_argument("sequences: a negative stream");
    const bool start = episode_start[static_cast<size_t>(r)] != 0;
    auto it = open.find(stream);
    if (it == open.end() || start) {
      // A stream's first row continues the episode the actor was in, unless it starts one.
      open[stream] = members.size();
      members.push_back({r});
      streams_.push_back(stream);
      fresh_.push_back(start ? 1 : 0);
    } else {
      members[it->second].push_back(r);
    }
  }
  for (const auto& m : members) {
    lengths_.push_back(static_cast<int>(m.size()));
    length_ = std::max(length_, static_cast<int>(m.size()));
  }
  rows_at_.assign(static_cast<size_t>(length_) * members.size(), -1);
  for (size_t s = 0; s < members.size(); ++s)
    for (size_t t = 0; t < members[s].size(); ++t) rows_at_[t * members.size() + s] = members[s][t];
}

Matrix Sequences::at(const Matrix& m, int t) const { return stacked(m, t, t + 1); }

Matrix Sequences::mask(int t) const { return stacked_mask(t, t + 1); }

SequenceBatch make_sequence_batch(const std::vector<const StepChunk*>& chunks, double gamma,
                                  double lambda, double reward_clip) {
  return make_sequence_batch(std::vector<std::vector<const StepChunk*>>{chunks}, gamma, lambda,
                             reward_clip);
}

SequenceBatch make_sequence_batch(const std::vector<std::vector<const StepChunk*>>& segments,
                                  double gamma, double lambda, double reward_clip) {
  if (segments.empty()) throw std::invalid_argument("make_sequence_batch: no segments");
  SequenceBatch b;
  std::vector<PpoBatch> parts;
  std::vector<int> stream;
  std::vector<uint8_t> start;
  // Each segment's copies are streams of their own: copy i of segment k is stream offset_k + i.
  std::vector<const StepChunk*> first_of_stream;
  std::vector<int> copy_of_stream;
  int hidden_policy = -1, hidden_value = -1;
  for (const std::vector<const StepChunk*>& chunks : segments) {
    parts.push_back(make_ppo_batch(chunks, gamma, lambda, reward_clip));
    const StepChunk& first = *chunks.front();
    const int envs = first.envs;
    if (first.policy_h.rows() != envs || first.policy_c.rows() != envs ||
        first.value_h.rows() != envs || first.value_c.rows() != envs ||
        first.policy_c.cols() != first.policy_h.cols() ||
        first.value_c.cols() != first.value_h.cols())
      throw std::invalid_argument("make_sequence_batch: the first chunk has no recurrent states");
    if (hidden_policy >= 0 && (first.policy_h.cols() != hidden_policy ||
                               first.value_h.cols() != hidden_value))
      throw std::invalid_argument("make_sequence_batch: segments of different hidden sizes");
    hidden_policy = static_cast<int>(first.policy_h.cols());
    hidden_value = static_cast<int>(first.value_h.cols());
    const int offset = static_cast<int>(first_of_stream.size());
    for (int i = 0; i < envs; ++i) {
      first_of_stream.push_back(&first);
      copy_of_stream.push_back(i);
    }
    std::vector<uint8_t> ended(static_cast<size_t>(envs), 0);
    for (const StepChunk* c : chunks)
      for (int t = 0; t < c->steps; ++t)
        for (int i = 0; i < envs; ++i) {
          const size_t k =
              static_cast<size_t>(t) * static_cast<size_t>(envs) + static_cast<size_t>(i);
          stream.push_back(offset + i);
          start.push_back(ended[static_cast<size_t>(i)]);
          ended[static_cast<size_t>(i)] = c->terminated[k] || c->truncated[k];
        }
  }
  b.steps = concatenate(parts);
  b.sequences = Sequences(stream, start);
  const int count = b.sequences.count();
  b.policy_state = LstmState<float>::zeros(count, hidden_policy);
  b.value_state = LstmState<float>::zeros(count, hidden_value);
  for (int s = 0; s < count; ++s) {
    if (b.sequences.fresh(s)) continue;
    const int global = b.sequences.stream_of(s);
    const StepChunk& first = *first_of_stream[static_cast<size_t>(global)];
    const int copy = copy_of_stream[static_cast<size_t>(global)];
    b.policy_state.h.row(s) = first.policy_h.row(copy);
    b.policy_state.c.row(s) = first.policy_c.row(copy);
    b.value_state.h.row(s) = first.value_h.row(copy);
    b.value_state.c.row(s) = first.value_c.row(copy);
  }
  return b;
}

Matrix Sequences::stacked(const Matrix& m, int begin, int end) const {
  const int k = count();
  Matrix out = Matrix::Zero(static_cast<Eigen::Index>(end - begin) * k, m.cols());
  for (int t = begin; t < end; ++t)
    for (int s = 0; s < k; ++s)
      if (const int r = row(t, s); r >= 0) out.row(static_cast<Eigen::Index>(t - begin) * k + s) = m.row(r);
  return out;
}

Matrix Sequences::stacked_mask(int begin, int end) const {
  const int k = count();
  Matrix out(static_cast<Eigen::Index>(end - begin) * k, 1);
  for (int t = begin; t < end; ++t)
    for (int s = 0; s < k; ++s)
      out(static_cast<Eigen::Index>(t - begin) * k + s, 0) = row(t, s) >= 0 ? 1.0f : 0.0f;
  return out;
}

Matrix RecurrentGaussianPolicy::act(const Matrix& obs, LstmState<float>& state,
                                    bool deterministic, Rng& rng, Matrix* log_prob) const {
  const Matrix mu = mean.predict_step(obs, state);
  const Matrix ls =
      Eigen::Map<const Matrix>(log_std.data(), 1, static_cast<Eigen::Index>(log_std.size()));
  Matrix actions = deterministic ? mu : nn::gaussian_sample(mu, ls, rng);
  if (log_prob != nullptr) {
    Tape<float> t(false);
    *log_prob = nn::gaussian_log_prob(t.constant(mu), t.constant(ls), t.constant(actions)).value();
  }
  return actions;
}

namespace {

nn::AdamOptions adam(double lr) {
  nn::AdamOptions o;
  o.learning_rate = static_cast<float>(lr);
  return o;  // gradient clipping, when configured, is over the whole network (below)
}

// Runs `net` over the sequences from `initial` in windows of `history` steps: each window on a
// tape of its own, its state entering as a constant (the gradient stops between windows), its
// steps stacked time-major (Sequences::stacked). `window_loss(tape, begin, end, outputs)` gives
// the window's share of the loss (1 x 1); the windows' losses are back-propagated into `grads`
// (if given) and their sum is returned.
double run_windows(
    const RecurrentNetwork& net, const Sequences& seq, const Matrix& observations,
    const LstmState<float>& initial, int history,
    const std::function<Var<float>(Tape<float>&, int, int, Var<float>)>& window_loss,
    RecurrentNetwork::Gradients* grads) {
  LstmState<float> state = initial;
  double total = 0;
  for (int begin = 0; begin < seq.length(); begin += history) {
    const int end = std::min(seq.length(), begin + history);
    Tape<float> tape;
    LstmVars<float> s{tape.constant(state.h), tape.constant(state.c)};
    const Var<float> out =
        net.run(tape, tape.constant(seq.stacked(observations, begin, end)), end - begin, s, grads);
    const Var<float> loss = window_loss(tape, begin, end, out);
    if (grads != nullptr) tape.backward(loss);
    total += loss.value()(0, 0);
    state = {s.h.value(), s.c.value()};
  }
  return total;
}

// The policy's means over the whole sequences (no windows) with `observations` in place of the
// batch's, on `tape`, stacked time-major over all steps; the stacked observations are a tape
// variable (`*inputs`, for their gradient) when `inputs` is given.
Var<float> whole_sequence_means(Tape<float>& tape, const RecurrentNetwork& net,
                                const Sequences& seq, const Matrix& observations,
                                const LstmState<float>& initial,
                                RecurrentNetwork::Gradients* grads, Var<float>* inputs) {
  LstmVars<float> s{tape.constant(initial.h), tape.constant(initial.c)};
  Matrix x = seq.stacked(observations, 0, seq.length());
  const Var<float> in = inputs ? tape.variable(std::move(x)) : tape.constant(std::move(x));
  if (inputs) *inputs = in;
  return net.run(tape, in, seq.length(), s, grads);
}

void check_batch(const SequenceBatch& b, int policy_hidden, int value_hidden) {
  const Eigen::Index n = b.steps.observations.rows();
  if (n == 0 || b.sequences.rows() != n || b.steps.actions.rows() != n ||
      b.steps.log_probs.rows() != n || b.steps.advantages.rows() != n ||
      b.steps.returns.rows() != n || b.steps.values.rows() != n)
    throw std::invalid_argument("sequence ppo: inconsistent batch");
  for (const auto& [state, hidden] : {std::pair{&b.policy_state, policy_hidden},
                                      std::pair{&b.value_state, value_hidden}})
    if (state->h.rows() != b.sequences.count() || state->h.cols() != hidden ||
        state->c.rows() != b.sequences.count() || state->c.cols() != hidden)
      throw std::invalid_argument("sequence ppo: an initial state per sequence expected");
}

// Scales the gradients of all parts together to a norm of at most max_norm (<= 0: no clipping).
void clip_together(std::vector<std::vector<float>*> parts, double max_norm) {
  if (!(max_norm > 0)) return;
  double sq = 0;
  for (const auto* p : parts)
    for (float g : *p) sq += static_cast<double>(g) * g;
  const double norm = std::sqrt(sq);
  if (norm <= max_norm) return;
  const float scale = static_cast<float>(max_norm / (norm + 1e-6));
  for (auto* p : parts)
    for (float& g : *p) g *= scale;
}

}  // namespace

PpoSequenceLearner::PpoSequenceLearner(int observation_size, int action_size,
                                       const PpoConfig& config, int history_length, uint64_t seed)
    : config_(config),
      history_(history_length),
      rng_(seed),
      log_std_opt_(static_cast<size_t>(std::max(action_size, 1)), adam(config.policy_lr)) {
  if (history_length < 1) throw InputError("history_length: expected an integer >= 1");
  if (config.regularizer != Regularizer::kNone && config.regularizer != Regularizer::kSgld)
    throw InputError(std::string("regularizer: ") + regularizer_name(config.regularizer) +
                     " is not available for recurrent policies (the reference has sgld only); "
                     "use none or sgld");
  if (config.hidden.size() != 2)
    throw InputError("hidden: a recurrent network takes two sizes (embedding, LSTM), got " +
                     std::to_string(config.hidden.size()));
  const int e = config.hidden[0], h = config.hidden[1];
  policy_.mean = RecurrentNetwork(observation_size, e, h, action_size);
  policy_.log_std.assign(static_cast<size_t>(action_size), static_cast<float>(config.initial_log_std));
  value_ = RecurrentNetwork(observation_size, e, h, 1);
  Rng init = rng_.split(1);
  policy_.mean.initialize_reference(init, 0.01, 1.0);
  value_.initialize_reference(init, 0.01, 1.0);
  const auto sizes = [](const RecurrentNetwork& n) {
    return std::array<size_t, 3>{n.embedding().layout().total, n.lstm().layout().total,
                                 n.output().layout().total};
  };
  const auto ps = sizes(policy_.mean), vs = sizes(value_);
  for (int k = 0; k < 3; ++k) {
    policy_opt_.emplace_back(ps[static_cast<size_t>(k)], adam(config.policy_lr));
    value_opt_.emplace_back(vs[static_cast<size_t>(k)], adam(config.value_lr));
  }
}

RecurrentPpoConfig RecurrentPpoConfig::from_config(const ConfigNode& node) {
  using C = RecurrentPpoConfig;
  static const KeyTable<RecurrentPpoConfig> table = KeyTable<RecurrentPpoConfig>{{
      {"history_length",
       [](const ConfigNode& v, C& c) { c.history_length = int_in_range(v, 1, 100000); }},
  }}.with(ppo_keys());
  if (node.has("minibatches"))
    node["minibatches"].fail(
        "recurrent PPO takes one full-batch step per epoch (the reference's); remove the key");
  RecurrentPpoConfig c;
  c.hidden = {64, 64};  // the reference's embedding and LSTM sizes
  table.read(node, c);
  c.check(node);
  if (c.hidden.size() != 2)
    node["hidden"].fail("a recurrent network takes two sizes (embedding, LSTM)");
  if (c.regularizer != Regularizer::kNone && c.regularizer != Regularizer::kSgld)
    node["regularizer"].fail(std::string(regularizer_name(c.regularizer)) +
                             " is not available for recurrent policies (the reference has sgld "
                             "only); use none or sgld");
  return c;
}

std::vector<nn::Adam*> PpoSequenceLearner::optimizers() {
  return {&policy_opt_[0], &policy_opt_[1], &policy_opt_[2], &log_std_opt_,
          &value_opt_[0],  &value_opt_[1],  &value_opt_[2]};
}

std::vector<const nn::Adam*> PpoSequenceLearner::optimizers() const {
  return {&policy_opt_[0], &policy_opt_[1], &policy_opt_[2], &log_std_opt_,
          &value_opt_[0],  &value_opt_[1],  &value_opt_[2]};
}

const std::vector<std::string>& PpoSequenceLearner::optimizer_names() {
  static const std::vector<std::string> names = {
      "policy_embedding", "policy_lstm",  "policy_output", "log_std",
      "value_embedding",  "value_lstm",   "value_output"};
  return names;
}

void PpoSequenceLearner::restore(const RecurrentGaussianPolicy& policy,
                                 const RecurrentNetwork& value) {
  const auto same = [](const RecurrentNetwork& a, const RecurrentNetwork& b) {
    return a.embedding().layout() == b.embedding().layout() &&
           a.lstm().layout() == b.lstm().layout() && a.output().layout() == b.output().layout();
  };
  if (!same(policy.mean, policy_.mean) || policy.log_std.size() != policy_.log_std.size() ||
      !same(value, value_))
    throw InputError("sequence ppo: the restored networks do not match the configured shapes");
  policy_ = policy;
  value_ = value;
}

double PpoSequenceLearner::policy_loss(const SequenceBatch& batch, const Matrix& advantages,
                                       RecurrentNetwork::Gradients* grads,
                                       std::vector<float>* log_std_grad, PpoStats* stats) const {
  check_batch(batch, policy_.mean.hidden_size(), value_.hidden_size());
  const Sequences& seq = batch.sequences;
  const float n = static_cast<float>(seq.rows());
  const float clip = static_cast<float>(config_.clip);
  const Eigen::Index actions = static_cast<Eigen::Index>(policy_.log_std.size());
  std::vector<float> log_std = policy_.log_std;  // the tape's parameter points at it
  double kl = 0, clipped = 0;
  const double surrogate = run_windows(
      policy_.mean, seq, batch.steps.observations, batch.policy_state, history_,
      [&](Tape<float>& tape, int begin, int end, Var<float> mu) {
        const Var<float> ls = tape.parameter(log_std.data(), 1, actions,
                                             log_std_grad ? log_std_grad->data() : nullptr);
        const Matrix mask = seq.stacked_mask(begin, end);
        const Matrix old = seq.stacked(batch.steps.log_probs, begin, end);
        const Var<float> lp = nn::gaussian_log_prob(
            mu, ls, tape.constant(seq.stacked(batch.steps.actions, begin, end)));
        const Var<float> adv = tape.constant(seq.stacked(advantages, begin, end));
        const Var<float> ratio = exp(lp - tape.constant(old));
        const Var<float> gain =
            minimum(ratio * adv, clamp(ratio, 1.0f - clip, 1.0f + clip) * adv) * tape.constant(mask);
        if (stats != nullptr) {
          const Matrix r = ratio.value();
          kl += ((old - lp.value()).array() * mask.array()).sum();
          clipped += (((r.array() - 1.0f).abs() > clip).cast<float>() * mask.array()).sum();
        }
        return sum(gain) * (-1.0f / n);
      },
      grads);
  // The entropy depends on the log std alone: once, not per step.
  Tape<float> tape;
  const Var<float> ls = tape.parameter(log_std.data(), 1, actions,
                                       log_std_grad ? log_std_grad->data() : nullptr);
  const Var<float> entropy = nn::gaussian_entropy(ls);
  const Var<float> bonus = entropy * static_cast<float>(-config_.entropy_coeff);
  if (log_std_grad != nullptr) tape.backward(bonus);
  if (stats != nullptr) {
    stats->entropy = entropy.value()(0, 0);
    stats->approx_kl = kl / n;
    stats->clip_fraction = clipped / n;
  }
  return surrogate + bonus.value()(0, 0);
}

Matrix PpoSequenceLearner::worst_observations(const SequenceBatch& batch, double eps,
                                              Rng& rng) const {
  check_batch(batch, policy_.mean.hidden_size(), value_.hidden_size());
  const Sequences& seq = batch.sequences;
  const Matrix& obs = batch.steps.observations;
  const Matrix inv_var = Eigen::Map<const Matrix>(policy_.log_std.data(), 1,
                                                  static_cast<Eigen::Index>(policy_.log_std.size()))
                             .array()
                             .unaryExpr([](float l) { return std::exp(-2.0f * l); })
                             .matrix();
  // The clean means by the objective's own arithmetic, so that its gradient at the center is
  // exactly 0 (the search may then skip evaluating it, as SA-PPO's does).
  Matrix clean;
  {
    Tape<float> tape(false);
    clean = whole_sequence_means(tape, policy_.mean, seq, obs, batch.policy_state, nullptr, nullptr)
                .value();
  }
  const Matrix mask = seq.stacked_mask(0, seq.length());
  const attacks::BallObjective divergence = [&](const Matrix& states, Matrix* grad) {
    Tape<float> tape(grad != nullptr);
    Var<float> inputs;
    const Var<float> means = whole_sequence_means(tape, policy_.mean, seq, states,
                                                  batch.policy_state, nullptr, grad ? &inputs : nullptr);
    const Var<float> d = means - tape.constant(clean);
    const Var<float> per_row =
        row_sum(square(d) * tape.constant(inv_var.replicate(d.rows(), 1))) * tape.constant(mask);
    Matrix values = Matrix::Zero(states.rows(), 1);
    const Matrix& pv = per_row.value();
    const int k = seq.count();
    for (int t = 0; t < seq.length(); ++t)
      for (int s = 0; s < k; ++s)
        if (const int r = seq.row(t, s); r >= 0) values(r, 0) = pv(static_cast<Eigen::Index>(t) * k + s, 0);
    if (grad != nullptr) {
      tape.backward(sum(per_row));
      const Matrix g = tape.grad(inputs);
      grad->setZero(states.rows(), states.cols());
      for (int t = 0; t < seq.length(); ++t)
        for (int s = 0; s < k; ++s)
          if (const int r = seq.row(t, s); r >= 0) grad->row(r) = g.row(static_cast<Eigen::Index>(t) * k + s);
    }
    return values;
  };
  attacks::SgldOptions o;
  o.steps = config_.sgld_steps;
  o.beta = config_.sgld_beta;
  o.zero_gradient_at_center = true;
  const float clip = static_cast<float>(config_.observation_clip);
  return attacks::maximize_in_ball(obs, eps, divergence, o, rng, std::make_pair(-clip, clip));
}

double PpoSequenceLearner::regularizer(const SequenceBatch& batch, const Matrix& perturbed,
                                       RecurrentNetwork::Gradients* grads,
                                       std::vector<float>* log_std_grad) const {
  check_batch(batch, policy_.mean.hidden_size(), value_.hidden_size());
  const Sequences& seq = batch.sequences;
  if (perturbed.rows() != batch.steps.observations.rows() ||
      perturbed.cols() != batch.steps.observations.cols())
    throw std::invalid_argument("sequence ppo: perturbed observations of the wrong shape");
  Matrix clean;
  {
    Tape<float> tape(false);
    clean = whole_sequence_means(tape, policy_.mean, seq, batch.steps.observations,
                                 batch.policy_state, nullptr, nullptr)
                .value();
  }
  std::vector<float> log_std = policy_.log_std;
  Tape<float> tape(grads != nullptr || log_std_grad != nullptr);
  const Eigen::Index actions = static_cast<Eigen::Index>(log_std.size());
  const Var<float> ls =
      config_.robust_detach_log_std || log_std_grad == nullptr
          ? tape.constant(Eigen::Map<const Matrix>(log_std.data(), 1, actions))
          : tape.parameter(log_std.data(), 1, actions, log_std_grad->data());
  const Var<float> means =
      whole_sequence_means(tape, policy_.mean, seq, perturbed, batch.policy_state, grads, nullptr);
  const Var<float> d = means - tape.constant(clean);
  const Var<float> per_row = row_sum(square(d) * repeat_rows(exp(ls * -2.0f), d.rows()));
  const Var<float> mean =
      sum(per_row * tape.constant(seq.stacked_mask(0, seq.length()))) *
      (1.0f / static_cast<float>(seq.rows()));
  if (grads != nullptr || log_std_grad != nullptr) tape.backward(mean);
  return mean.value()(0, 0);
}

double PpoSequenceLearner::value_loss(const SequenceBatch& batch,
                                      RecurrentNetwork::Gradients* grads) const {
  check_batch(batch, policy_.mean.hidden_size(), value_.hidden_size());
  const Sequences& seq = batch.sequences;
  const float n = static_cast<float>(seq.rows());
  const float clip = static_cast<float>(config_.value_clip);
  return run_windows(
      value_, seq, batch.steps.observations, batch.value_state, history_,
      [&](Tape<float>& tape, int begin, int end, Var<float> v) {
        const Var<float> ret = tape.constant(seq.stacked(batch.steps.returns, begin, end));
        const Var<float> mask = tape.constant(seq.stacked_mask(begin, end));
        Var<float> err = square(v - ret);
        if (clip > 0) {
          const Var<float> old = tape.constant(seq.stacked(batch.steps.values, begin, end));
          err = maximum(err, square(old + nn::clamp(v - old, -clip, clip) - ret));
        }
        return sum(err * mask) * (1.0f / n);
      },
      grads);
}

PpoStats PpoSequenceLearner::update(const SequenceBatch& batch, double progress,
                                    double progress_step) {
  check_batch(batch, policy_.mean.hidden_size(), value_.hidden_size());
  const double scale = config_.anneal_lr ? std::max(0.0, 1.0 - progress) : 1.0;
  for (nn::Adam& a : policy_opt_) a.options().learning_rate = static_cast<float>(config_.policy_lr * scale);
  log_std_opt_.options().learning_rate = static_cast<float>(config_.policy_lr * scale);
  for (nn::Adam& a : value_opt_) a.options().learning_rate = static_cast<float>(config_.value_lr * scale);

  Matrix adv = batch.steps.advantages;
  const float mean = adv.mean();
  const float stdev = std::sqrt((adv.array() - mean).square().mean());
  adv = (adv.array() - mean) / (stdev + 1e-8f);
  if (batch.steps.advantage_bonus.size() > 0) {
    if (batch.steps.advantage_bonus.rows() != adv.rows())
      throw std::invalid_argument("sequence ppo: inconsistent bonus");
    adv += batch.steps.advantage_bonus;
  }

  PpoStats stats;
  RecurrentNetwork::Gradients pg = policy_.mean.zero_gradients(), vg = value_.zero_gradients();
  std::vector<float> lg(policy_.log_std.size());
  for (int epoch = 0; epoch < config_.epochs; ++epoch) {
    pg.zero();
    std::fill(lg.begin(), lg.end(), 0.0f);
    PpoStats epoch_stats;
    stats.policy_loss += policy_loss(batch, adv, &pg, &lg, &epoch_stats);
    stats.entropy += epoch_stats.entropy;
    stats.approx_kl += epoch_stats.approx_kl;
    stats.clip_fraction += epoch_stats.clip_fraction;
    if (config_.regularizer == Regularizer::kSgld) {
      // eps ramps per epoch, as the reference's scheduler steps once per full-batch step.
      const double p = progress + progress_step * (epoch + 1) / config_.epochs;
      const double ramp = config_.robust_ramp(p);
      const double eps = config_.robust_eps * ramp;
      stats.robust_eps = eps;
      if (eps > 0) {
        const auto start = std::chrono::steady_clock::now();
        const Matrix worst = worst_observations(batch, eps, rng_);
        RecurrentNetwork::Gradients rg = policy_.mean.zero_gradients();
        std::vector<float> rl(lg.size(), 0.0f);
        const double r = regularizer(batch, worst, &rg, &rl);
        const float kappa = static_cast<float>(config_.kappa);
        for (auto [dst, src] : {std::pair{&pg.embedding, &rg.embedding}, std::pair{&pg.lstm, &rg.lstm},
                                std::pair{&pg.output, &rg.output}, std::pair{&lg, &rl}})
          for (size_t i = 0; i < dst->size(); ++i) (*dst)[i] += kappa * (*src)[i];
        stats.regularizer += r / config_.epochs;
        stats.policy_loss += kappa * r;
        stats.regularizer_seconds +=
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      }
    }
    clip_together({&pg.embedding, &pg.lstm, &pg.output, &lg}, config_.max_grad_norm);
    policy_opt_[0].step(policy_.mean.embedding().parameters(), pg.embedding);
    policy_opt_[1].step(policy_.mean.lstm().parameters(), pg.lstm);
    policy_opt_[2].step(policy_.mean.output().parameters(), pg.output);
    log_std_opt_.step(policy_.log_std, lg);

    vg.zero();
    stats.value_loss += value_loss(batch, &vg);
    clip_together({&vg.embedding, &vg.lstm, &vg.output}, config_.max_grad_norm);
    value_opt_[0].step(value_.embedding().parameters(), vg.embedding);
    value_opt_[1].step(value_.lstm().parameters(), vg.lstm);
    value_opt_[2].step(value_.output().parameters(), vg.output);
  }
  const double epochs = std::max(1, config_.epochs);
  stats.policy_loss /= epochs;
  stats.value_loss /= epochs;
  stats.entropy /= epochs;
  stats.approx_kl /= epochs;
  stats.clip_fraction /= epochs;
  return stats;
}

}  // namespace sa_rl::algorithms
