#include "sa_rl/attacks/paad.h"

#include <stdexcept>

namespace sa_rl::attacks {

nn::Matrix paad_perturb(const ObservationMap& actor, const nn::Matrix& states,
                        const nn::Matrix& directions, double eps, const BallScale& scale,
                        const PaadActorOptions& options, Rng& rng) {
  if (states.cols() != actor.input_size() || directions.rows() != states.rows() ||
      directions.cols() != actor.output_size())
    throw std::invalid_argument("paad_perturb: states or directions do not fit the victim");
  if (options.start_steps < 1) throw std::invalid_argument("paad_perturb: start_steps < 1");
  check_ball_scale(scale, states.cols());
  const Eigen::Index n = states.rows(), dim = states.cols();
  auto width = [&](Eigen::Index j) {
    return static_cast<float>(eps) * (scale.empty() ? 1.0f : scale[static_cast<size_t>(j)]);
  };
  // The random start where the gradient is taken.
  nn::Matrix start = states;
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < dim; ++j)
      start(i, j) += static_cast<float>(rng.uniform(-1.0, 1.0)) * width(j) /
                     static_cast<float>(options.start_steps);
  const BallObjective f = paad_direction(actor, actor.predict(states), directions);
  nn::Matrix grad = nn::Matrix::Zero(n, dim);
  f(start, &grad);
  const float direction = options.sign == PaadActorOptions::Sign::kAlong ? 1.0f : -1.0f;
  nn::Matrix out = states;
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < dim; ++j) {
      const float g = grad(i, j);
      const float sign = g > 0 ? 1.0f : (g < 0 ? -1.0f : 0.0f);
      out(i, j) += direction * sign * width(j);
    }
  return out;
}

nn::Matrix simplex_direction(const nn::Matrix& director_actions) {
  nn::Matrix d(director_actions.rows(), director_actions.cols() + 1);
  d.leftCols(director_actions.cols()) = director_actions;
  d.col(director_actions.cols()) = -director_actions.rowwise().sum();
  return d;
}

nn::Matrix paad_q_perturb(const nn::Network& q, const nn::Matrix& states,
                          const nn::Matrix& director_actions, double eps, const BallScale& scale,
                          const std::optional<std::pair<float, float>>& clip) {
  if (states.cols() != q.input_size() || director_actions.rows() != states.rows() ||
      director_actions.cols() != q.output_size() - 1)
    throw std::invalid_argument(
        "paad_q_perturb: states or director actions do not fit the Q network (the director "
        "has one output fewer than the victim has actions)");
  check_ball_scale(scale, states.cols());
  // The clean distribution from the same arithmetic as the objective's pass, so that at the zero
  // start p(s') - p0 is exactly 0, as in the reference (p0 is the same call, detached).
  nn::InputGradient<float> clean(q);
  const nn::Matrix p0 = softmax_rows(clean.forward(states));
  const BallObjective f = paad_q_direction(q, p0, simplex_direction(director_actions));
  nn::Matrix grad = nn::Matrix::Zero(states.rows(), states.cols());
  f(states, &grad);
  nn::Matrix out = states;
  for (Eigen::Index i = 0; i < states.rows(); ++i)
    for (Eigen::Index j = 0; j < states.cols(); ++j) {
      const float g = grad(i, j);
      const float w = static_cast<float>(eps) * (scale.empty() ? 1.0f : scale[static_cast<size_t>(j)]);
      out(i, j) += (g > 0 ? w : (g < 0 ? -w : 0.0f));
    }
  if (clip) out = out.cwiseMax(clip->first).cwiseMin(clip->second);
  return out;
}

}  // namespace sa_rl::attacks
