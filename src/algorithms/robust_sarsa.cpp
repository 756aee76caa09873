#include "sa_rl/algorithms/robust_sarsa.h"

#include <chrono>
#include <numeric>

#include "sa_rl/algorithms/minibatches.h"
#include "sa_rl/bounds/bounds.h"
#include "sa_rl/common/error.h"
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

Matrix join(const Matrix& s, const Matrix& a) {
  Matrix x(s.rows(), s.cols() + a.cols());
  x << s, a;
  return x;
}

}  // namespace

nn::Network train_robust_sarsa(const std::string& env_name, const GaussianPolicy& policy,
                               const nn::ObservationFilter& filter, const RobustSarsaConfig& c,
                               uint64_t seed, RobustSarsaReport* report) {
  if (c.iterations < 1 || c.envs < 1 || c.epochs < 1 || c.minibatches < 1 ||
      c.steps_per_iteration < c.envs || c.steps_per_iteration / c.envs * c.envs < c.minibatches) {
    throw InputError(
        "robust sarsa: iterations, envs, epochs, minibatches must be >= 1 and "
        "steps_per_iteration a multiple of envs with at least one row per minibatch");
  }
  if (!(c.eps >= 0) || !(c.lambda >= 0) || !(c.learning_rate > 0) ||
      !(c.gamma >= 0 && c.gamma <= 1))
    throw InputError(
        "robust sarsa: eps and lambda must be >= 0, learning_rate > 0, gamma in [0, 1]");
  const auto start = std::chrono::steady_clock::now();
  envs::VectorEnv env(env_name, c.envs, seed, 1);
  const int d = env.observation_size(), k = env.action_size();
  if (policy.mean.input_size() != d || policy.mean.output_size() != k || filter.size() != d)
    throw InputError("robust sarsa: the policy does not fit " + env_name);
  Rng rng(seed * 7 + 3);
  Rng init = rng.split(1);
  nn::Network q =
      nn::Network::mlp(d + k, c.hidden, 1, nn::Activation::kTanh, nn::Activation::kIdentity);
  q.initialize_orthogonal(init, std::sqrt(2.0), 1.0);
  nn::AdamOptions o;
  o.learning_rate = static_cast<float>(c.learning_rate);
  nn::Adam adam(q.layout().total, o);
  std::vector<float> grad(q.layout().total);

  const int steps = c.steps_per_iteration / c.envs;
  Matrix obs = filter.normalize(env.reset().cast<float>());
  Matrix action = act(policy, obs, c.deterministic, rng);
  std::vector<float> radius(static_cast<size_t>(d + k), 0.0f);
  for (int it = 0; it < c.iterations; ++it) {
    // Transitions (s, a, r, s', a', bootstrap?) of every copy, step-major.
    const Eigen::Index rows = static_cast<Eigen::Index>(steps) * c.envs;
    Matrix s(rows, d), a(rows, k), s2(rows, d), a2(rows, k), r(rows, 1), live(rows, 1);
    for (int t = 0; t < steps; ++t) {
      const envs::VectorStep st = env.step(action.cast<double>());
      Matrix next_obs = filter.normalize(st.observations.cast<float>());
      Matrix next_action = act(policy, next_obs, c.deterministic, rng);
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
          a2.row(row) = act(policy, last, c.deterministic, rng);
        } else {
          s2.row(row) = next_obs.row(i);
          a2.row(row) = next_action.row(i);
        }
      }
      obs = std::move(next_obs);
      action = std::move(next_action);
    }
    // Sarsa targets with the critic as it was before this round's updates.
    const Matrix target =
        r.array() + static_cast<float>(c.gamma) * live.array() * q.predict(join(s2, a2)).array();
    const Matrix x = join(s, a);
    const double ramp =
        c.eps_ramp > 0 ? std::min(1.0, (it + 1) / (c.eps_ramp * c.iterations)) : 1.0;
    const float eps = static_cast<float>(c.eps * ramp);
    for (int j = 0; j < k; ++j) radius[static_cast<size_t>(d + j)] = eps;
    std::vector<int> index(static_cast<size_t>(rows));
    std::iota(index.begin(), index.end(), 0);
    const size_t minibatch = static_cast<size_t>(rows) / static_cast<size_t>(c.minibatches);
    double td_sum = 0, robust_sum = 0;
    int updates = 0;
    for (int epoch = 0; epoch < c.epochs; ++epoch) {
      shuffle(index, rng);
      for (int mb = 0; mb < c.minibatches; ++mb) {
        const size_t begin = static_cast<size_t>(mb) * minibatch, end = begin + minibatch;
        const Matrix xb = rows_of(x, index, begin, end);
        std::fill(grad.begin(), grad.end(), 0.0f);
        Tape<float> tape;
        Var<float> qsa = q.forward(tape, tape.constant(xb), &grad);
        Var<float> td = nn::mse_loss(qsa, rows_of(target, index, begin, end));
        Var<float> loss = td;
        if (eps > 0 && c.lambda > 0) {
          const bounds::OutputBounds<float> b =
              bounds::compute_bounds(tape, q, bounds::linf_box<float>(xb, radius),
                                     bounds::Method::kCrownIbp, nullptr, &grad);
          Var<float> robust =
              nn::mean(nn::square(nn::maximum(nn::abs(b.upper - qsa), nn::abs(b.lower - qsa))));
          loss = loss + robust * static_cast<float>(c.lambda);
          robust_sum += robust.value()(0, 0);
        }
        tape.backward(loss);
        adam.step(q.parameters(), grad);
        td_sum += td.value()(0, 0);
        ++updates;
      }
    }
    if (report != nullptr) {
      report->td_loss.push_back(td_sum / updates);
      report->robust_loss.push_back(robust_sum / updates);
    }
  }
  if (report != nullptr)
    report->seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return q;
}

}  // namespace sa_rl::algorithms
