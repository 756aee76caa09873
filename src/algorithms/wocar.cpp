#include "sa_rl/algorithms/wocar.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "sa_rl/algorithms/ddpg.h"
#include "sa_rl/algorithms/minibatches.h"
#include "sa_rl/bounds/bounds.h"
#include "sa_rl/common/error.h"
#include "sa_rl/nn/losses.h"
#include "sa_rl/nn/tape.h"

namespace sa_rl::algorithms {

using nn::Matrix;
using nn::Tape;
using nn::Var;

const char* worst_q_schedule_name(WorstQSchedule s) {
  switch (s) {
    case WorstQSchedule::kConstant:
      return "constant";
    case WorstQSchedule::kLinear:
      return "linear";
    case WorstQSchedule::kExp:
      return "exp";
    case WorstQSchedule::kStage:
      return "stage";
    case WorstQSchedule::kStageLinear:
      return "stage-linear";
  }
  return "?";
}

double worst_q_weight(WorstQSchedule schedule, double w, long n, long total) {
  const double share = total > 0 ? static_cast<double>(n) / static_cast<double>(total) : 1.0;
  double weight = w;
  switch (schedule) {
    case WorstQSchedule::kConstant:
      break;
    case WorstQSchedule::kLinear:
      weight = w * share;
      break;
    case WorstQSchedule::kExp:
      weight = std::pow(w * share, 3.0);
      break;
    case WorstQSchedule::kStage:
      weight = 2 * n < total ? 0.0 : w;
      break;
    case WorstQSchedule::kStageLinear: {
      const double stage = w / 0.8 * static_cast<double>(total);
      weight = static_cast<double>(n) <= stage && stage > 0 ? w * static_cast<double>(n) / stage : w;
      break;
    }
  }
  return std::min(weight, 1.0);
}

WocarConfig WocarConfig::from_config(const ConfigNode& node) {
  using C = WocarConfig;
  using V = ConfigNode;
  static const KeyTable<WocarConfig> table = KeyTable<WocarConfig>{{
      {"q_lr", [](const V& v, C& c) { c.q_lr = number_in_range(v, 0, 1, true); }},
      {"q_epochs", [](const V& v, C& c) { c.q_epochs = int_in_range(v, 1, 10000); }},
      {"tau", [](const V& v, C& c) { c.tau = number_in_range(v, 0, 1, true); }},
      {"weight_schedule",
       [](const V& v, C& c) {
         c.weight_schedule = one_of<WorstQSchedule>(
             v, {{"constant", WorstQSchedule::kConstant},
                 {"linear", WorstQSchedule::kLinear},
                 {"exp", WorstQSchedule::kExp},
                 {"stage", WorstQSchedule::kStage},
                 {"stage-linear", WorstQSchedule::kStageLinear}});
       }},
      {"q_weight", [](const V& v, C& c) { c.q_weight = number_in_range(v, 0, 1e3); }},
      {"q_hidden",
       [](const V& v, C& c) {
         const ConfigNode list = v.as_sequence();
         c.q_hidden.clear();
         if (list.size() > 16) v.fail("expected at most 16 hidden layers");
         for (size_t i = 0; i < list.size(); ++i)
           c.q_hidden.push_back(int_in_range(list[i], 1, 1 << 14));
       }},
      {"q_activation",
       [](const V& v, C& c) {
         try {
           c.q_activation = nn::activation_from_string(v.as_string());
         } catch (const InputError& e) {
           v.fail(e.what());
         }
       }},
      {"worst_eps", [](const V& v, C& c) { c.worst_eps = number_in_range(v, 0, 1e3); }},
      {"worst_steps", [](const V& v, C& c) { c.worst_steps = int_in_range(v, 1, 100000); }},
  }}.with(ppo_keys());
  WocarConfig c;
  table.read(node, c);
  c.check(node);
  return c;
}

namespace {

// Global step t of consecutive chunks: the chunk and its local step.
struct StepIndex {
  const StepChunk* chunk;
  int step;
};

}  // namespace

WorstQTransitions worst_q_transitions(const std::vector<const StepChunk*>& chunks,
                                      double reward_clip) {
  if (chunks.empty()) throw std::invalid_argument("worst_q_transitions: no chunks");
  const int envs = chunks.front()->envs;
  std::vector<StepIndex> steps;
  for (const StepChunk* c : chunks) {
    if (c->envs != envs) throw std::invalid_argument("worst_q_transitions: different env counts");
    for (int t = 0; t < c->steps; ++t) steps.push_back({c, t});
  }
  WorstQTransitions out;
  const Eigen::Index obs = chunks.front()->observations.cols();
  const Eigen::Index act = chunks.front()->actions.cols();
  const Eigen::Index rows =
      steps.empty() ? 0 : static_cast<Eigen::Index>(steps.size() - 1) * envs;
  out.states.resize(rows, obs);
  out.next_states.resize(rows, obs);
  out.actions.resize(rows, act);
  out.rewards.resize(rows, 1);
  out.not_done.resize(rows, 1);
  Eigen::Index row = 0;
  for (size_t t = 0; t + 1 < steps.size(); ++t) {
    const StepIndex now = steps[t], next = steps[t + 1];
    for (int i = 0; i < envs; ++i, ++row) {
      const Eigen::Index r = static_cast<Eigen::Index>(now.step) * envs + i;
      const Eigen::Index rn = static_cast<Eigen::Index>(next.step) * envs + i;
      out.states.row(row) = now.chunk->observations.row(r);
      out.next_states.row(row) = next.chunk->observations.row(rn);
      out.actions.row(row) = now.chunk->actions.row(r);
      out.rewards(row, 0) = static_cast<float>(
          std::clamp(static_cast<double>(now.chunk->rewards(r, 0)), -reward_clip, reward_clip));
      const size_t k = static_cast<size_t>(r);
      const bool ended = now.chunk->terminated[k] != 0 || now.chunk->truncated[k] != 0;
      out.not_done(row, 0) = ended ? 0.0f : 1.0f;
    }
  }
  return out;
}

WorstQTransitions concatenate(const std::vector<WorstQTransitions>& parts) {
  if (parts.size() == 1) return parts.front();
  WorstQTransitions out;
  out.states = stack_rows(parts, &WorstQTransitions::states);
  out.actions = stack_rows(parts, &WorstQTransitions::actions);
  out.rewards = stack_rows(parts, &WorstQTransitions::rewards);
  out.next_states = stack_rows(parts, &WorstQTransitions::next_states);
  out.not_done = stack_rows(parts, &WorstQTransitions::not_done);
  return out;
}

std::pair<Matrix, Matrix> mean_box(const nn::Network& mean, const Matrix& states, double eps) {
  Tape<float> tape(false);
  const bounds::InputBox<float> box = bounds::linf_box(states, static_cast<float>(eps));
  const bounds::OutputBounds<float> b = bounds::compute_bounds(tape, mean, box, bounds::Method::kIbp);
  return {b.lower.value(), b.upper.value()};
}

std::pair<Matrix, Matrix> reference_style_mean_box(const nn::Network& mean, const Matrix& states,
                                                   double eps) {
  // tanh once, on the input box (monotone), then each layer's affine map by interval
  // arithmetic, no activation between them: the reference's module order (CtsPolicy registers
  // its activation before its layers).
  Matrix lower = (states.array() - static_cast<float>(eps)).tanh();
  Matrix upper = (states.array() + static_cast<float>(eps)).tanh();
  size_t tensor = 0;
  for (const nn::LayerSpec& layer : mean.layers()) {
    if (layer.type != nn::LayerType::kDense)
      throw std::invalid_argument("reference_style_mean_box: dense layers only");
    const nn::ParameterTensor& w = mean.layout().tensors[tensor];
    const nn::ParameterTensor& b = mean.layout().tensors[tensor + 1];
    tensor += 2;
    const Eigen::Map<const Matrix> weights(mean.parameters().data() + w.offset, w.shape[0],
                                           static_cast<Eigen::Index>(w.size / w.shape[0]));
    const Eigen::Map<const Matrix> bias(mean.parameters().data() + b.offset, 1,
                                        static_cast<Eigen::Index>(b.size));
    const Matrix centre = (lower + upper) / 2.0f, radius = (upper - lower) / 2.0f;
    Matrix c = centre * weights.transpose();
    c.rowwise() += bias.row(0);
    const Matrix r = radius * weights.cwiseAbs().transpose();
    lower = c - r;
    upper = c + r;
  }
  return {lower, upper};
}

Matrix worst_actions(const nn::Network& q, const nn::Network& mean, const Matrix& states,
                     double eps, int steps) {
  const auto [lower, upper] = mean_box(mean, states, eps);
  Matrix a = mean.predict(states).cwiseMax(lower).cwiseMin(upper);
  const Matrix step = (upper - lower) / static_cast<float>(steps);
  const Eigen::Index s = states.cols(), n = states.rows(), k = a.cols();
  nn::InputGradient<float> grad(q);
  Matrix input(n, s + k);
  input.leftCols(s) = states;
  const Matrix ones = Matrix::Ones(n, 1);
  for (int i = 0; i < steps; ++i) {
    input.rightCols(k) = a;
    grad.forward(input);
    const Matrix g = grad.backward(ones).rightCols(k);
    // Descent on Q: the worst action for the agent.
    a = (a.array() - step.array() * g.array().sign()).matrix().cwiseMax(lower).cwiseMin(upper);
  }
  return a;
}

namespace {

Matrix concat_columns(const Matrix& a, const Matrix& b) {
  Matrix m(a.rows(), a.cols() + b.cols());
  m << a, b;
  return m;
}

}  // namespace

WorstQLearner::WorstQLearner(int observation_size, int action_size, const WocarConfig& config,
                             uint64_t seed)
    : config_(config),
      rng_(seed),
      q_(nn::Network::mlp(observation_size + action_size, config.q_hidden, 1, config.q_activation,
                          nn::Activation::kIdentity)),
      target_(q_),
      opt_(q_.layout().total, [&] {
        nn::AdamOptions o;
        o.learning_rate = static_cast<float>(config.q_lr);
        o.epsilon = 1e-5f;  // the reference's Adam(eps=1e-5)
        return o;
      }()) {
  // The reference's orthogonal initialization (hidden gain sqrt(2), output 1); the target a copy.
  Rng init = rng_.split(1);
  q_.initialize_orthogonal(init, std::sqrt(2.0), 1.0);
  target_ = q_;
}

void WorstQLearner::restore(const nn::Network& q, const nn::Network& target) {
  if (!(q.layout() == q_.layout()) || !(target.layout() == q_.layout()))
    throw InputError("wocar: the restored worst-Q networks do not match the configured shapes");
  q_ = q;
  target_ = target;
}

Matrix WorstQLearner::target_values(const Matrix& states, const Matrix& actions) const {
  return target_.predict(concat_columns(states, actions));
}

WorstQLearner::Stats WorstQLearner::update(const WorstQTransitions& data,
                                           const nn::Network& policy_mean, double progress) {
  const Eigen::Index n = data.size();
  if (n < config_.minibatches)
    throw std::invalid_argument("wocar: fewer transitions than minibatches");
  const double scale = config_.anneal_lr ? std::max(0.0, 1.0 - progress) : 1.0;
  opt_.options().learning_rate = static_cast<float>(config_.q_lr * scale);
  std::vector<int> index(static_cast<size_t>(n));
  std::iota(index.begin(), index.end(), 0);
  const size_t minibatch = static_cast<size_t>(n) / static_cast<size_t>(config_.minibatches);
  std::vector<float> g(q_.layout().total);
  Stats stats;
  int updates = 0;
  for (int epoch = 0; epoch < config_.q_epochs; ++epoch) {
    shuffle(index, rng_);
    for (int mb = 0; mb < config_.minibatches; ++mb) {
      const size_t begin = static_cast<size_t>(mb) * minibatch, end = begin + minibatch;
      const Matrix s = rows_of(data.states, index, begin, end);
      const Matrix next = rows_of(data.next_states, index, begin, end);
      // The worst action in s' under the online Q; its value under the target.
      const Matrix worst =
          worst_actions(q_, policy_mean, next, config_.worst_eps, config_.worst_steps);
      const Matrix target =
          rows_of(data.rewards, index, begin, end).array() +
          static_cast<float>(config_.gamma) * rows_of(data.not_done, index, begin, end).array() *
              target_.predict(concat_columns(next, worst)).array();
      std::fill(g.begin(), g.end(), 0.0f);
      Tape<float> t;
      Var<float> v = q_.forward(
          t, t.constant(concat_columns(s, rows_of(data.actions, index, begin, end))), &g);
      Var<float> loss = nn::mse_loss(v, target);
      t.backward(loss);
      opt_.step(q_.parameters(), g);
      soft_update(target_, q_, config_.tau);
      stats.loss = loss.value()(0, 0);
      stats.mean_loss += stats.loss;
      stats.mean_target += target.mean();
      ++updates;
    }
  }
  stats.mean_loss /= updates;
  stats.mean_target /= updates;
  return stats;
}

}  // namespace sa_rl::algorithms
