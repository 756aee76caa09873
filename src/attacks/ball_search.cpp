#include "sa_rl/attacks/ball_search.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <memory>
#include <stdexcept>

#include "sa_rl/common/error.h"

namespace sa_rl::attacks {

using nn::Matrix;
using nn::Tape;
using nn::Var;

void check_ball_scale(const BallScale& scale, Eigen::Index dim) {
  if (scale.empty()) return;
  if (static_cast<Eigen::Index>(scale.size()) != dim) {
    throw InputError("ball scale: " + std::to_string(scale.size()) + " entries for " +
                     std::to_string(dim) + " observation dimensions");
  }
  for (float v : scale) {
    if (!(v >= 0) || !std::isfinite(v))
      throw InputError("ball scale: expected finite entries >= 0");
  }
}

Matrix maximize_in_ball(const Matrix& center, double eps, const BallObjective& objective,
                        const SgldOptions& options, Rng& rng,
                        std::optional<std::pair<float, float>> clip, const BallScale& scale) {
  if (!(eps >= 0) || !std::isfinite(eps)) throw InputError("eps: expected a finite number >= 0");
  if (options.steps < 0) throw InputError("steps: expected an integer >= 0");
  check_ball_scale(scale, center.cols());
  Matrix s = center;
  if (eps == 0 || options.steps == 0) return s;
  const double step = options.step_size > 0 ? options.step_size : eps / options.steps;
  const Eigen::Index dim = center.cols();
  // Per dimension: the scale, step and radius.
  auto unit = [&](Eigen::Index j) { return scale.empty() ? 1.0 : double(scale[j]); };
  std::vector<double> h_of(static_cast<size_t>(dim)), noise_of(static_cast<size_t>(dim));
  std::vector<float> radius_of(static_cast<size_t>(dim));
  for (Eigen::Index j = 0; j < dim; ++j) {
    h_of[static_cast<size_t>(j)] = step * unit(j);
    radius_of[static_cast<size_t>(j)] = static_cast<float>(eps * unit(j));
  }
  // Per entry of the row-major states: the step, the ball's faces, this step's noise scale and
  // normal draw, the direction. Flat arrays keep the per-entry loops free of the generator and
  // of divisions.
  const auto n = static_cast<size_t>(s.size());
  std::vector<float> step_of(n), low_of(n), high_of(n);
  std::vector<double> noise(n), draw_x(n), draw_s(n, 0.5), direction(n);
  std::vector<unsigned char> unsure(n);
  for (size_t i = 0; i < n; ++i) {
    const size_t j = i % static_cast<size_t>(dim);
    step_of[i] = static_cast<float>(h_of[j]);
    low_of[i] = center.data()[i] - radius_of[j];
    high_of[i] = center.data()[i] + radius_of[j];
  }
  // Into the ball (and the observation range): after the random start and after every step.
  auto project = [&] {
    float* v = s.data();
    for (size_t i = 0; i < n; ++i) v[i] = std::min(std::max(v[i], low_of[i]), high_of[i]);
    if (clip) {
      for (size_t i = 0; i < n; ++i) v[i] = std::min(std::max(v[i], clip->first), clip->second);
    }
  };
  if (options.start != SgldOptions::Start::kCenter) {
    for (Eigen::Index row = 0, i = 0; row < s.rows(); ++row) {
      for (Eigen::Index j = 0; j < dim; ++j, ++i) {
        const double h = h_of[static_cast<size_t>(j)], r = eps * unit(j);
        double offset = 0;
        switch (options.start) {
          case SgldOptions::Start::kUniformStep:
            offset = rng.uniform(-h, h);
            break;
          case SgldOptions::Start::kSignStep:
            offset = rng.normal() > 0 ? h : -h;
            break;
          case SgldOptions::Start::kUniformBall:
            offset = rng.uniform(-r, r);
            break;
          case SgldOptions::Start::kCenter:
            break;
        }
        s.data()[i] += static_cast<float>(offset);
      }
    }
    project();
  }
  std::vector<double> packed_x, packed_s;
  Matrix grad(s.rows(), s.cols());
  for (int k = 0; k < options.steps; ++k) {
    // The noise scale of step k, per dimension.
    size_t noisy_dims = 0;
    for (Eigen::Index j = 0; j < dim; ++j) {
      const double h = h_of[static_cast<size_t>(j)];
      double scale_k = 0;
      if (options.beta > 0 && h > 0) {
        scale_k = options.noise == SgldOptions::Noise::kConstant
                      ? std::sqrt(2.0 / h) * options.beta
                      : std::sqrt(2.0 * h) * options.beta / (k + 2);
      }
      noise_of[static_cast<size_t>(j)] = scale_k;
      noisy_dims += scale_k > 0;
    }
    for (size_t i = 0; i < n; i += static_cast<size_t>(dim))
      std::copy(noise_of.begin(), noise_of.end(), noise.begin() + static_cast<std::ptrdiff_t>(i));
    grad.setZero();
    if (k > 0 || options.start != SgldOptions::Start::kCenter || !options.zero_gradient_at_center)
      objective(s, &grad);
    // One draw per noisy entry, in entry order (the order the search has always used).
    if (noisy_dims == static_cast<size_t>(dim)) {
      rng.normal_parts(n, draw_x.data(), draw_s.data());
    } else if (noisy_dims > 0) {
      const size_t m = noisy_dims * static_cast<size_t>(s.rows());
      packed_x.resize(m);
      packed_s.resize(m);
      rng.normal_parts(m, packed_x.data(), packed_s.data());
      for (size_t i = 0, p = 0; i < n; ++i) {
        if (noise[i] > 0) {
          draw_x[i] = packed_x[p];
          draw_s[i] = packed_s[p++];
        }
      }
    }
    // The sign of g + noise * N(0, 1) as if computed in full, with N = x m(s) (Rng::NormalParts).
    // Same signs (or a zero term): the sum has that sign. Opposed: the noise term's size is
    // bracketed without the logarithm by 2 (1 - s) / (1 + s) <= -log s <= (1 - s) / sqrt(s),
    // i.e. 4 (1 - s) / (s (1 + s)) <= m^2 <= 2 (1 - s) / s^1.5 (cross-multiplied below, with a
    // 1e-9 margin for the rounding of either side), and computed only when |g| falls inside.
    size_t unsure_count = 0;
    for (size_t i = 0; i < n; ++i) {
      const double g = grad.data()[i], nz = noise[i], x = draw_x[i], q = draw_s[i];
      // Non-short-circuit logic: the signs are random, branches on them would mispredict.
      const bool opposed = g * x < 0;
      const double a = nz * nz * x * x, gg = g * g, t = 2.0 * a * (1.0 - q);
      const bool noise_wins = 2.0 * t > gg * q * (1.0 + q) * (1.0 + 1e-9);
      const bool gradient_wins = t * t < gg * gg * q * q * q * (1.0 - 1e-9);
      const bool noisy = nz > 0;
      const bool take_noise = noisy & ((g == 0) | (opposed & noise_wins));
      direction[i] = take_noise ? x : g;
      unsure[i] = noisy & opposed & !noise_wins & !gradient_wins;
      unsure_count += unsure[i];
    }
    if (unsure_count > 0) {
      for (size_t i = 0; i < n; ++i) {
        if (unsure[i])
          direction[i] = grad.data()[i] + noise[i] * Rng::NormalParts{draw_x[i], draw_s[i]}.value();
      }
    }
    float* v = s.data();
    for (size_t i = 0; i < n; ++i) {
      const double d = direction[i];
      v[i] += d > 0 ? step_of[i] : (d < 0 ? -step_of[i] : 0.0f);
    }
    project();
  }
  return s;
}

ObservationMap::ObservationMap(const nn::RecurrentNetwork& network,
                               const nn::LstmState<float>& state)
    : recurrent_(&network), state_(&state) {
  if (state.h.cols() != network.hidden_size() || state.c.cols() != network.hidden_size() ||
      state.h.rows() != state.c.rows())
    throw std::invalid_argument("ObservationMap: the LSTM state does not fit the network");
}

int ObservationMap::input_size() const {
  return network_ != nullptr ? network_->input_size() : recurrent_->input_size();
}

int ObservationMap::output_size() const {
  return network_ != nullptr ? network_->output_size() : recurrent_->output_size();
}

Matrix ObservationMap::predict(const Matrix& x) const {
  if (network_ != nullptr) return network_->predict(x);
  if (x.rows() != state_->h.rows())
    throw std::invalid_argument("ObservationMap: " + std::to_string(x.rows()) +
                                " rows for a recurrent step from " +
                                std::to_string(state_->h.rows()) + " states");
  nn::LstmState<float> paused = *state_;
  return recurrent_->predict_step(x, paused);
}

Var<float> ObservationMap::forward(Tape<float>& tape, Var<float> x) const {
  if (network_ != nullptr) return network_->forward(tape, x);
  if (x.value().rows() != state_->h.rows())
    throw std::invalid_argument("ObservationMap: the rows are not the recurrent states'");
  nn::LstmVars<float> paused{tape.constant(state_->h), tape.constant(state_->c)};
  return recurrent_->step(tape, x, paused);
}

namespace {

// Runs `f` on a tape whose input is the states (gradient to *grad if given) and returns the
// per-row values.
template <typename F>
Matrix evaluate(const Matrix& states, Matrix* grad, F f) {
  Tape<float> t(grad != nullptr);
  Var<float> x = grad != nullptr
                     ? t.parameter(states.data(), states.rows(), states.cols(), grad->data())
                     : t.constant(states);
  Var<float> values = f(t, x);
  if (grad != nullptr) t.backward(nn::sum(values));
  return values.value();
}

// An objective through the tape-free pass (bit-identical to the network on a tape): `head` maps
// the network's outputs to per-row values and, when asked, to d(sum of values)/d(outputs); the
// input gradient is the network's backward of that. The buffers belong to one search (the
// objective's copies share them); the pass reads the network's weights, so the network must
// outlive the objective, as it did on the tape.
template <typename Head>
BallObjective through_network(const ObservationMap& map, Head head) {
  if (map.feed_forward() == nullptr) {
    // A recurrent step: on a tape, the head's output gradient taken back through it.
    struct Step {
      ObservationMap map;
      Head head;
      Matrix output_grad;
    };
    auto step = std::make_shared<Step>(Step{map, std::move(head), {}});
    return [step](const Matrix& s, Matrix* grad) {
      Step& w = *step;
      Tape<float> t(grad != nullptr);
      Var<float> x = grad != nullptr ? t.parameter(s.data(), s.rows(), s.cols(), grad->data())
                                     : t.constant(s);
      Var<float> y = w.map.forward(t, x);
      Matrix values = w.head(y.value(), grad != nullptr ? &w.output_grad : nullptr);
      if (grad != nullptr) t.backward(nn::sum(y * t.constant(w.output_grad)));
      return values;
    };
  }
  const nn::Network& net = *map.feed_forward();
  struct Work {
    nn::InputGradient<float> pass;
    Matrix output_grad;
    Head head;
  };
  auto work = std::make_shared<Work>(Work{nn::InputGradient<float>(net), {}, std::move(head)});
  return [work](const Matrix& s, Matrix* grad) {
    Work& w = *work;
    Matrix values = w.head(w.pass.forward(s), grad != nullptr ? &w.output_grad : nullptr);
    if (grad != nullptr) *grad += w.pass.backward(w.output_grad);
    return values;
  };
}

void check_rows(Eigen::Index rows, Eigen::Index expected, const char* what) {
  if (rows != expected) throw std::invalid_argument(std::string(what) + ": batch size changed");
}

}  // namespace

BallObjective gaussian_mean_divergence(const ObservationMap& mean, Matrix clean_mean,
                                       std::vector<float> log_std) {
  if (static_cast<int>(log_std.size()) != mean.output_size() ||
      clean_mean.cols() != mean.output_size()) {
    throw std::invalid_argument("gaussian_mean_divergence: sizes of the mean and log_std differ");
  }
  Matrix inv_var(1, mean.output_size());
  for (int j = 0; j < mean.output_size(); ++j)
    inv_var(0, j) = std::exp(-2.0f * log_std[static_cast<size_t>(j)]);
  // sum_j inv_var_j (mu_j - clean_j)^2; its gradient in mu is 2 (inv_var .* d), d = mu - clean.
  return through_network(
      mean, [clean_mean = std::move(clean_mean), inv_var, d = Matrix(), weighted = Matrix()](
                const Matrix& mu, Matrix* output_grad) mutable {
        check_rows(mu.rows(), clean_mean.rows(), "gaussian_mean_divergence");
        d = mu - clean_mean;
        const auto weights = inv_var.row(0).array();
        weighted = d.array().square().rowwise() * weights;
        if (output_grad != nullptr) *output_grad = 2.0f * (d.array().rowwise() * weights);
        return Matrix(weighted.rowwise().sum());
      });
}

BallObjective negative_value(const ObservationMap& value) {
  if (value.output_size() != 1) throw std::invalid_argument("negative_value: V has one output");
  // The critic attack's ten passes per perturb call on a few states: the tape's set-up was most
  // of their time.
  return through_network(value, [](const Matrix& v, Matrix* output_grad) {
    if (output_grad != nullptr) output_grad->setConstant(v.rows(), 1, -1.0f);
    return Matrix(-v);
  });
}

BallObjective negative_q_of_policy(const nn::Network& q, const ObservationMap& mean,
                                   Matrix states) {
  if (q.input_size() != mean.input_size() + mean.output_size() || q.output_size() != 1) {
    throw InputError("the critic takes " + std::to_string(q.input_size()) + " inputs and has " +
                     std::to_string(q.output_size()) + " outputs; expected state + action (" +
                     std::to_string(mean.input_size() + mean.output_size()) + ") and 1");
  }
  return [&q, mean, states = std::move(states)](const Matrix& s, Matrix* grad) {
    return evaluate(s, grad, [&](Tape<float>& t, Var<float> x) {
      return -q.forward(t, nn::concat_cols(t.constant(states), mean.forward(t, x)));
    });
  };
}

BallObjective action_divergence(const nn::Network& actor, Matrix clean_actions,
                                std::vector<float> action_scale) {
  if (clean_actions.cols() != actor.output_size() ||
      (!action_scale.empty() && static_cast<int>(action_scale.size()) != actor.output_size())) {
    throw InputError(
        "action_divergence: the actions or the action scale do not match the actor's " +
        std::to_string(actor.output_size()) + " outputs");
  }
  Matrix weight(1, actor.output_size());
  for (int j = 0; j < actor.output_size(); ++j) {
    const float sd = action_scale.empty() ? 1.0f : action_scale[static_cast<size_t>(j)];
    if (!(sd > 0)) throw InputError("action_divergence: action scale entries must be > 0");
    weight(0, j) = 1.0f / (sd * sd * static_cast<float>(actor.output_size()));
  }
  return [&actor, clean_actions = std::move(clean_actions), weight](const Matrix& s, Matrix* grad) {
    if (s.rows() != clean_actions.rows())
      throw std::invalid_argument("action_divergence: batch size changed");
    return evaluate(s, grad, [&](Tape<float>& t, Var<float> x) {
      Var<float> d = actor.forward(t, x) - t.constant(clean_actions);
      return nn::row_sum(nn::square(d) * t.constant(weight.replicate(s.rows(), 1)));
    });
  };
}

namespace {

void check_actions(const nn::Network& q, const std::vector<int>& actions, const char* what) {
  for (const int a : actions) {
    if (a < 0 || a >= q.output_size()) {
      throw std::invalid_argument(std::string(what) + ": action " + std::to_string(a) +
                                  " outside the Q network's " + std::to_string(q.output_size()) +
                                  " outputs");
    }
  }
}

// PA-AD's f = cos(x, d) + ||x|| per row of x (the change of the victim's output), and its
// gradient in x when `grad` is given. d cos / dx = d / (|x| |d|) - (x.d) x / (|x|^3 |d|) (below
// the floor, a constant |x|); d|x|/dx = x / |x| (0 at x = 0).
Matrix direction_score(const Matrix& x, const Matrix& d, Matrix* grad) {
  constexpr float kFloor = 1e-8f;
  Matrix f(x.rows(), 1);
  if (grad != nullptr) grad->resize(x.rows(), x.cols());
  for (Eigen::Index i = 0; i < x.rows(); ++i) {
    const float nx = x.row(i).norm(), nd = d.row(i).norm();
    const float fx = std::max(nx, kFloor), fd = std::max(nd, kFloor);
    const float dot = x.row(i).dot(d.row(i));
    f(i, 0) = dot / (fx * fd) + nx;
    if (grad == nullptr) continue;
    auto g = grad->row(i);
    g = d.row(i) / (fx * fd);
    if (nx > kFloor) g -= x.row(i) * (dot / (nx * nx * nx * fd));
    if (nx > 0) g += x.row(i) / nx;
  }
  return f;
}

}  // namespace

Matrix softmax_rows(const Matrix& values) {
  Matrix p(values.rows(), values.cols());
  for (Eigen::Index i = 0; i < values.rows(); ++i) {
    const float m = values.row(i).maxCoeff();
    p.row(i) = (values.row(i).array() - m).exp();
    p.row(i) /= p.row(i).sum();
  }
  return p;
}

BallObjective paad_direction(const ObservationMap& actor, Matrix clean_actions,
                             Matrix directions) {
  if (clean_actions.cols() != actor.output_size() || directions.cols() != actor.output_size() ||
      directions.rows() != clean_actions.rows())
    throw std::invalid_argument("paad_direction: actions or directions do not match the actor");
  return through_network(actor, [a0 = std::move(clean_actions), d = std::move(directions)](
                                    const Matrix& a, Matrix* output_grad) {
    check_rows(a.rows(), a0.rows(), "paad_direction");
    return direction_score(a - a0, d, output_grad);
  });
}

BallObjective paad_q_direction(const nn::Network& q, Matrix clean_probabilities,
                               Matrix directions) {
  if (clean_probabilities.cols() != q.output_size() || directions.cols() != q.output_size() ||
      directions.rows() != clean_probabilities.rows())
    throw std::invalid_argument(
        "paad_q_direction: probabilities or directions do not match the Q network");
  return through_network(q, [p0 = std::move(clean_probabilities), d = std::move(directions),
                             g = Matrix()](const Matrix& values, Matrix* output_grad) mutable {
    check_rows(values.rows(), p0.rows(), "paad_q_direction");
    const Matrix p = softmax_rows(values);
    const Matrix f = direction_score(p - p0, d, output_grad != nullptr ? &g : nullptr);
    if (output_grad != nullptr) {
      // Through the softmax: dp/dQ^T g = p .* (g - p.g) per row.
      output_grad->resize(values.rows(), values.cols());
      for (Eigen::Index i = 0; i < values.rows(); ++i) {
        const float pg = p.row(i).dot(g.row(i));
        output_grad->row(i) = p.row(i).array() * (g.row(i).array() - pg);
      }
    }
    return f;
  });
}

BallObjective greedy_margin(const nn::Network& q, std::vector<int> actions) {
  check_actions(q, actions, "greedy_margin");
  if (q.output_size() < 2) throw std::invalid_argument("greedy_margin: needs at least 2 actions");
  return through_network(
      q, [actions = std::move(actions)](const Matrix& values, Matrix* output_grad) {
        check_rows(values.rows(), static_cast<Eigen::Index>(actions.size()), "greedy_margin");
        const Eigen::Index n = values.rows(), k = values.cols();
        Matrix margins(n, 1);
        if (output_grad != nullptr) output_grad->setZero(n, k);
        for (Eigen::Index i = 0; i < n; ++i) {
          // max_{j != y} Q_j as the row's max with Q_y pushed below every other entry (ties: the
          // first index, as maxCoeff).
          const int y = actions[static_cast<size_t>(i)];
          Eigen::Index best = 0;
          float top = values(i, 0) + (y == 0 ? -1e30f : 0.0f);
          for (Eigen::Index j = 1; j < k; ++j) {
            const float v = values(i, j) + (j == y ? -1e30f : 0.0f);
            if (v > top) top = v, best = j;
          }
          margins(i, 0) = top - values(i, y);
          if (output_grad != nullptr) {
            (*output_grad)(i, best) += 1.0f;
            (*output_grad)(i, y) += -1.0f;
          }
        }
        return margins;
      });
}

BallObjective q_cross_entropy(const nn::Network& q, std::vector<int> actions) {
  check_actions(q, actions, "q_cross_entropy");
  return through_network(q, [actions = std::move(actions), log_p = Matrix()](
                                const Matrix& values, Matrix* output_grad) mutable {
    check_rows(values.rows(), static_cast<Eigen::Index>(actions.size()), "q_cross_entropy");
    const Eigen::Index n = values.rows();
    // nn::log_softmax's arithmetic, row by row; the loss is -log p_y.
    log_p.resize(n, values.cols());
    Matrix loss(n, 1);
    for (Eigen::Index i = 0; i < n; ++i) {
      const float m = values.row(i).maxCoeff();
      const float lse = m + std::log((values.row(i).array() - m).exp().sum());
      log_p.row(i) = values.row(i).array() - lse;
      loss(i, 0) = -log_p(i, actions[static_cast<size_t>(i)]);
    }
    if (output_grad != nullptr) {
      // d/dQ of -log p_y = p - e_y (the tape's -e_y + p, exact in either order).
      *output_grad = log_p.array().exp();
      for (Eigen::Index i = 0; i < n; ++i) (*output_grad)(i, actions[static_cast<size_t>(i)]) -= 1;
    }
    return loss;
  });
}

BallObjective blend(BallObjective a, BallObjective b, double alpha) {
  return [a = std::move(a), b = std::move(b), alpha](const Matrix& s, Matrix* grad) {
    Matrix ga, gb;
    if (grad != nullptr) {
      ga = Matrix::Zero(s.rows(), s.cols());
      gb = Matrix::Zero(s.rows(), s.cols());
    }
    const Matrix va = a(s, grad != nullptr ? &ga : nullptr);
    const Matrix vb = b(s, grad != nullptr ? &gb : nullptr);
    const float w = static_cast<float>(alpha);
    if (grad != nullptr) *grad += w * ga + (1 - w) * gb;
    return Matrix(w * va + (1 - w) * vb);
  };
}

}  // namespace sa_rl::attacks
