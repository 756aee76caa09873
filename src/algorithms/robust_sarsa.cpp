#include "sa_rl/algorithms/collectors.h"
#include "sa_rl/algorithms/robust_sarsa.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>

#include "sa_rl/algorithms/ddpg.h"
#include "sa_rl/algorithms/minibatches.h"
#include "sa_rl/algorithms/off_policy.h"
#include "sa_rl/bounds/bounds.h"
#include "sa_rl/common/error.h"
#include "sa_rl/common/thread_pool.h"
#include "sa_rl/envs/vector_env.h"
#include "sa_rl/nn/losses.h"
#include "sa_rl/nn/optimizer.h"

namespace sa_rl::algorithms {

using nn::Matrix;
using nn::Tape;
using nn::Var;

namespace {

Matrix act(const GaussianPolicy& policy, const Matrix& obs, bool deterministic, Rng& rng) {
  return deterministic ? policy.mode(obs, nullptr) : policy.sample(obs, rng, nullptr);
}

// The frozen policy's actions on the rollouts: every copy at once (the copies in `ended` start
// a new episode with this observation), or one copy's action at an observation it does not go
// on from (a time-limited episode's last one). A recurrent policy carries each copy's state.
class SarsaActing {
 public:
  SarsaActing(const SarsaPolicy& policy, int copies, bool deterministic)
      : policy_(policy), deterministic_(deterministic) {
    if (policy.recurrent)
      state_ = nn::LstmState<float>::zeros(copies, policy.recurrent->mean.hidden_size());
  }
  Matrix act(const Matrix& obs, const std::vector<uint8_t>* ended, Rng& rng) {
    if (!policy_.recurrent) return sa_rl::algorithms::act(*policy_.feed_forward, obs, deterministic_, rng);
    before_ = state_;  // what peek() goes on from: the state before the episodes restarted
    if (ended != nullptr) state_.reset_rows(*ended);
    return policy_.recurrent->act(obs, state_, deterministic_, rng);
  }
  Matrix peek(const Matrix& obs, int copy, Rng& rng) const {
    if (!policy_.recurrent) return sa_rl::algorithms::act(*policy_.feed_forward, obs, deterministic_, rng);
    nn::LstmState<float> s{before_.h.row(copy), before_.c.row(copy)};
    return policy_.recurrent->act(obs, s, deterministic_, rng);
  }

 private:
  const SarsaPolicy& policy_;
  bool deterministic_;
  nn::LstmState<float> state_, before_;
};

Matrix join(const Matrix& s, const Matrix& a) {
  Matrix x(s.rows(), s.cols() + a.cols());
  x << s, a;
  return x;
}

}  // namespace

int SarsaPolicy::input_size() const {
  return feed_forward ? feed_forward->mean.input_size() : recurrent->mean.input_size();
}

int SarsaPolicy::output_size() const {
  return feed_forward ? feed_forward->mean.output_size() : recurrent->mean.output_size();
}

nn::Network train_robust_sarsa(const std::string& env_name, const SarsaPolicy& policy,
                               const nn::ObservationFilter& filter, const RobustSarsaConfig& c,
                               uint64_t seed, RobustSarsaReport* report) {
  std::vector<RobustSarsaReport> reports;
  std::vector<nn::Network> q =
      train_robust_sarsa_grid(env_name, policy, filter, c, {{c.eps, c.lambda}}, seed, 1, &reports);
  if (report != nullptr) *report = std::move(reports.front());
  return std::move(q.front());
}

std::vector<nn::Network> train_robust_sarsa_grid(
    const std::string& env_name, const SarsaPolicy& policy, const nn::ObservationFilter& filter,
    const RobustSarsaConfig& c, const std::vector<RobustSarsaGridPoint>& grid, uint64_t seed,
    int threads, std::vector<RobustSarsaReport>* reports) {
  if (c.iterations < 1 || c.envs < 1 || c.epochs < 1 || c.minibatches < 1 ||
      c.steps_per_iteration < c.envs || c.steps_per_iteration / c.envs * c.envs < c.minibatches) {
    throw InputError(
        "robust sarsa: iterations, envs, epochs, minibatches must be >= 1 and "
        "steps_per_iteration a multiple of envs with at least one row per minibatch");
  }
  if (grid.empty() || threads < 1) throw InputError("robust sarsa: an empty grid or no threads");
  for (const RobustSarsaGridPoint& g : grid) {
    if (!(g.eps >= 0) || !(g.lambda >= 0))
      throw InputError("robust sarsa: eps and lambda must be >= 0");
  }
  if (!(c.learning_rate > 0) || !(c.gamma >= 0 && c.gamma <= 1))
    throw InputError("robust sarsa: learning_rate must be > 0, gamma in [0, 1]");
  const auto start = std::chrono::steady_clock::now();
  envs::VectorEnv env(env_name, c.envs, seed, 1);
  const int d = env.observation_size(), k = env.action_size();
  if (policy.input_size() != d || policy.output_size() != k || filter.size() != d)
    throw InputError("robust sarsa: the policy does not fit " + env_name);
  // One rollout stream for the whole grid: the policy is frozen and the collection draws from
  // its own stream, so every critic sees what it would see trained alone with this seed.
  Rng rng(seed * 7 + 3);
  struct Critic {
    nn::Network q;
    nn::Adam adam;
    std::vector<float> grad;
    std::vector<float> radius;
    RobustSarsaReport report;
  };
  std::vector<Critic> critics;
  critics.reserve(grid.size());
  nn::AdamOptions o;
  o.learning_rate = static_cast<float>(c.learning_rate);
  for (size_t g = 0; g < grid.size(); ++g) {
    Rng init = rng.split(1);
    nn::Network q =
        nn::Network::mlp(d + k, c.hidden, 1, nn::Activation::kTanh, nn::Activation::kIdentity);
    q.initialize_orthogonal(init, std::sqrt(2.0), 1.0);
    const size_t n = q.layout().total;
    critics.push_back({std::move(q),
                       nn::Adam(n, o),
                       std::vector<float>(n),
                       std::vector<float>(static_cast<size_t>(d + k), 0.0f),
                       {}});
  }
  ThreadPool pool(std::min<int>(threads, static_cast<int>(grid.size())));

  const int steps = c.steps_per_iteration / c.envs;
  SarsaActing acting(policy, c.envs, c.deterministic);
  Matrix obs = filter.normalize(env.reset().cast<float>());
  Matrix action = acting.act(obs, nullptr, rng);
  for (int it = 0; it < c.iterations; ++it) {
    // Transitions (s, a, r, s', a', bootstrap?) of every copy, step-major.
    const Eigen::Index rows = static_cast<Eigen::Index>(steps) * c.envs;
    Matrix s(rows, d), a(rows, k), s2(rows, d), a2(rows, k), r(rows, 1), live(rows, 1);
    for (int t = 0; t < steps; ++t) {
      const envs::VectorStep st = env.step(action.cast<double>());
      Matrix next_obs = filter.normalize(st.observations.cast<float>());
      std::vector<uint8_t> ended(static_cast<size_t>(c.envs));
      for (int i = 0; i < c.envs; ++i) ended[static_cast<size_t>(i)] = st.terminated[i] || st.truncated[i];
      Matrix next_action = acting.act(next_obs, &ended, rng);
      for (int i = 0; i < c.envs; ++i) {
        const Eigen::Index row = static_cast<Eigen::Index>(t) * c.envs + i;
        s.row(row) = obs.row(i);
        a.row(row) = action.row(i);
        r(row, 0) = static_cast<float>(st.rewards(i));
        live(row, 0) = st.terminated[i] ? 0.0f : 1.0f;
        if (st.truncated[i] && !st.terminated[i]) {
          // Bootstrap a time-limited episode from its last state, with the policy's action.
          const Matrix last = filter.normalize(st.final_observations.row(i).cast<float>());
          s2.row(row) = last;
          a2.row(row) = acting.peek(last, i, rng);
        } else {
          s2.row(row) = next_obs.row(i);
          a2.row(row) = next_action.row(i);
        }
      }
      obs = std::move(next_obs);
      action = std::move(next_action);
    }
    const Matrix x = join(s, a), x2 = join(s2, a2);
    const double ramp =
        c.eps_ramp > 0 ? std::min(1.0, (it + 1) / (c.eps_ramp * c.iterations)) : 1.0;
    const size_t minibatch = static_cast<size_t>(rows) / static_cast<size_t>(c.minibatches);
    // Each critic's minibatches come from a copy of the stream; the copies draw alike (the
    // shuffles depend on the row count only), so the stream goes on from any one of them.
    std::vector<Rng> after(grid.size(), rng);
    pool.parallel_for(static_cast<int>(grid.size()), [&](int g) {
      Critic& cr = critics[static_cast<size_t>(g)];
      Rng& shuffles = after[static_cast<size_t>(g)];
      // Sarsa targets with the critic as it was before this round's updates.
      const Matrix target =
          r.array() + static_cast<float>(c.gamma) * live.array() * cr.q.predict(x2).array();
      const float eps = static_cast<float>(grid[static_cast<size_t>(g)].eps * ramp);
      const double lambda = grid[static_cast<size_t>(g)].lambda;
      for (int j = 0; j < k; ++j) cr.radius[static_cast<size_t>(d + j)] = eps;
      std::vector<int> index(static_cast<size_t>(rows));
      std::iota(index.begin(), index.end(), 0);
      double td_sum = 0, robust_sum = 0;
      int updates = 0;
      for (int epoch = 0; epoch < c.epochs; ++epoch) {
        shuffle(index, shuffles);
        for (int mb = 0; mb < c.minibatches; ++mb) {
          const size_t begin = static_cast<size_t>(mb) * minibatch, end = begin + minibatch;
          const Matrix xb = rows_of(x, index, begin, end);
          std::fill(cr.grad.begin(), cr.grad.end(), 0.0f);
          Tape<float> tape;
          Var<float> qsa = cr.q.forward(tape, tape.constant(xb), &cr.grad);
          Var<float> td = nn::mse_loss(qsa, rows_of(target, index, begin, end));
          Var<float> loss = td;
          if (eps > 0 && lambda > 0) {
            const bounds::OutputBounds<float> b =
                bounds::compute_bounds(tape, cr.q, bounds::linf_box<float>(xb, cr.radius),
                                       bounds::Method::kCrownIbp, nullptr, &cr.grad);
            Var<float> robust =
                nn::mean(nn::square(nn::maximum(nn::abs(b.upper - qsa), nn::abs(b.lower - qsa))));
            loss = loss + robust * static_cast<float>(lambda);
            robust_sum += robust.value()(0, 0);
          }
          tape.backward(loss);
          cr.adam.step(cr.q.parameters(), cr.grad);
          td_sum += td.value()(0, 0);
          ++updates;
        }
      }
      cr.report.td_loss.push_back(td_sum / updates);
      cr.report.robust_loss.push_back(robust_sum / updates);
    });
    rng = after.front();
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::vector<nn::Network> out;
  if (reports != nullptr) reports->clear();
  for (Critic& cr : critics) {
    out.push_back(std::move(cr.q));
    cr.report.seconds = seconds;
    if (reports != nullptr) reports->push_back(std::move(cr.report));
  }
  return out;
}

nn::Network train_robust_sarsa_deterministic(const std::string& env_name, const nn::Network& actor,
                                             const DeterministicSarsaConfig& c, uint64_t seed,
                                             RobustSarsaReport* report) {
  if (c.sample_size < 1 || c.updates < 1 || c.batch_size < 1 || c.wait_updates < 0 ||
      c.ramp_updates < 0 || !(c.learning_rate > 0) || !(c.tau > 0 && c.tau <= 1) ||
      !(c.gamma >= 0 && c.gamma <= 1) || !(c.action_eps >= 0) || !(c.lambda >= 0)) {
    throw InputError(
        "robust sarsa: sample_size, updates, batch_size >= 1; learning_rate > 0; tau in (0, 1]; "
        "gamma in [0, 1]; action_eps, lambda >= 0");
  }
  const auto start = std::chrono::steady_clock::now();
  envs::VectorEnv env(env_name, 1, seed, 1);
  const int d = env.observation_size(), k = env.action_size();
  if (actor.input_size() != d || actor.output_size() != k)
    throw InputError("robust sarsa: the actor does not fit " + env_name);
  if (!c.action_scale.empty() && static_cast<int>(c.action_scale.size()) != k)
    throw InputError("robust sarsa: action_scale has " + std::to_string(c.action_scale.size()) +
                     " entries for " + std::to_string(k) + " actions");
  Rng rng(seed * 7 + 5);
  // The sample: the frozen actor with its exploration noise, as the agent trained.
  ReplayBuffer buffer(c.sample_size, d, k);
  DeterministicCollector collector(env);
  while (buffer.size() < c.sample_size) {
    const int steps = static_cast<int>(std::min<int64_t>(256, c.sample_size - buffer.size()));
    add_transitions(buffer, collector.collect_steps(actor, &c.noise, false, steps, rng),
                    c.bootstrap_truncated);
  }
  Rng init = rng.split(1);
  nn::Network q =
      nn::Network::mlp(d + k, c.hidden, 1, nn::Activation::kRelu, nn::Activation::kIdentity);
  for (size_t t = 0; t + 1 < q.layout().tensors.size(); t += 2) {
    const nn::ParameterTensor& w = q.layout().tensors[t];
    const nn::ParameterTensor& b = q.layout().tensors[t + 1];
    const double bound = std::sqrt(6.0 / static_cast<double>(w.shape[1]));  // kaiming_uniform_
    for (size_t i = 0; i < w.size; ++i)
      q.parameters()[w.offset + i] = static_cast<float>(init.uniform(-bound, bound));
    for (size_t i = 0; i < b.size; ++i)
      q.parameters()[b.offset + i] = static_cast<float>(init.normal());
  }
  nn::Network target = q;
  nn::AdamOptions o;
  o.learning_rate = static_cast<float>(c.learning_rate);
  nn::Adam adam(q.layout().total, o);
  std::vector<float> grad(q.layout().total);
  Matrix radius_row = Matrix::Ones(1, d + k);
  radius_row.leftCols(d).setZero();
  for (int j = 0; j < k; ++j)
    radius_row(0, d + j) = c.action_scale.empty() ? 1.0f : c.action_scale[static_cast<size_t>(j)];
  double td_sum = 0, robust_sum = 0;
  int in_report = 0;
  const int report_every = std::max(1, c.updates / 50);
  for (int u = 0; u < c.updates; ++u) {
    const TransitionBatch b = buffer.sample(c.batch_size, rng);
    const Matrix next_q = target.predict(join(b.next_states, actor.predict(b.next_states)));
    const Matrix y =
        b.rewards.array() + static_cast<float>(c.gamma) * (1.0f - b.done.array()) * next_q.array();
    std::fill(grad.begin(), grad.end(), 0.0f);
    Tape<float> t;
    const Matrix x = join(b.states, b.actions);
    Var<float> loss = nn::mse_loss(q.forward(t, t.constant(x), &grad), y) * 0.5f;
    td_sum += loss.value()(0, 0);
    const double ramp =
        c.ramp_updates == 0
            ? (u >= c.wait_updates ? 1.0 : 0.0)
            : std::clamp(static_cast<double>(u - c.wait_updates) / c.ramp_updates, 0.0, 1.0);
    const double eps = c.action_eps * ramp;
    if (eps > 0 && c.lambda > 0) {
      const Matrix r = (radius_row * static_cast<float>(eps)).replicate(x.rows(), 1);
      const bounds::InputBox<float> box{x - r, x + r};
      const bounds::OutputBounds<float> ob = bounds::mixed_bounds(
          t, q, box, static_cast<float>(ramp), bounds::Method::kCrownIbp, nullptr, &grad);
      Var<float> width = nn::mean(ob.upper - ob.lower);
      robust_sum += width.value()(0, 0);
      loss = loss + width * static_cast<float>(c.lambda);
    }
    t.backward(loss);
    adam.step(q.parameters(), grad);
    soft_update(target, q, c.tau);
    if (++in_report == report_every || u + 1 == c.updates) {
      if (report != nullptr) {
        report->td_loss.push_back(td_sum / in_report);
        report->robust_loss.push_back(robust_sum / in_report);
      }
      td_sum = robust_sum = 0;
      in_report = 0;
    }
  }
  if (report != nullptr)
    report->seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return q;
}

}  // namespace sa_rl::algorithms
