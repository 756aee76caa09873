#pragma once

// The one inner maximization over B(s) = {s' : ||s' - s||_inf <= eps}: SGLD with sign steps,
// projected to the ball (seed appendix C.2, Algorithms 2-3). SA-PPO's SGLD regularizer and the
// critic, MAD, RS and RS+MAD attacks all call maximize_in_ball with their objective; the convex
// counterpart (an upper bound instead of a lower one) is sa_rl::bounds.

#include <functional>
#include <optional>
#include <utility>
#include <vector>

#include "sa_rl/common/rng.h"
#include "sa_rl/nn/network.h"
#include "sa_rl/nn/recurrent_network.h"

namespace sa_rl::attacks {

// A victim's network of the observation, as the objectives below differentiate it: a
// feed-forward network, or one step of a recurrent network from fixed per-row LSTM states (the
// batch's rows; the victim's state is paused while its step is attacked, as the ATLA reference
// pauses its agent's). Holds pointers: the network and the state outlive it.
class ObservationMap {
 public:
  ObservationMap(const nn::Network& network) : network_(&network) {}  // NOLINT: implicit
  // Throws std::invalid_argument if the state does not fit the network's hidden size.
  ObservationMap(const nn::RecurrentNetwork& network, const nn::LstmState<float>& state);

  int input_size() const;
  int output_size() const;
  // The feed-forward network (the tape-free fast path), or null for a recurrent step.
  const nn::Network* feed_forward() const { return network_; }
  // Throws std::invalid_argument for a recurrent step given other rows than its state's.
  nn::Matrix predict(const nn::Matrix& x) const;
  nn::Var<float> forward(nn::Tape<float>& tape, nn::Var<float> x) const;

 private:
  const nn::Network* network_ = nullptr;
  const nn::RecurrentNetwork* recurrent_ = nullptr;
  const nn::LstmState<float>* state_ = nullptr;
};

// Per-row objective values (batch x 1) of a batch of candidate states and, when `grad` is not
// null, the gradient of their sum with respect to the states (batch x dim).
using BallObjective = std::function<nn::Matrix(const nn::Matrix& states, nn::Matrix* grad)>;

struct SgldOptions {
  int steps = 10;
  double step_size = 0;  // 0: eps / steps
  // Inverse temperature as the reference uses it: the gradient noise is
  // sqrt(2 / step_size) * beta * N(0, 1) before the sign (kConstant, the SA-PPO reference) or
  // sqrt(2 * step_size) * beta / (k + 2) at step k (kDecaying, the SA-DDPG reference). With
  // beta = 1e-5 it only matters where the gradient vanishes (a divergence at s' = s), which is
  // what lets the search leave s.
  double beta = 1e-5;
  enum class Noise { kConstant, kDecaying };
  Noise noise = Noise::kConstant;
  // Where the search starts: at s; at s + U(-step, step) per dimension (the SA-DDPG reference's
  // attacks); at a random corner s + sign(N(0, 1)) * step (its SGLD regularizer); at
  // s + U(-eps, eps) (PGD's random start, the SA-DQN reference).
  enum class Start { kCenter, kUniformStep, kSignStep, kUniformBall };
  Start start = Start::kCenter;
  // The caller's promise that the objective's gradient at the center is exactly 0 (a divergence
  // from the center's own output computed by the same arithmetic, as SA-PPO's regularizer has
  // it): the first step from kCenter then skips evaluating it. The result is unchanged.
  bool zero_gradient_at_center = false;

  // PGD as the SA-DQN reference runs it (its attack, its regularizer, the adversarial-training
  // baseline): `steps` signed steps of eps / steps from a uniform start in the ball, no noise.
  static SgldOptions pgd(int steps) {
    SgldOptions o;
    o.steps = steps;
    o.beta = 0;
    o.start = Start::kUniformBall;
    return o;
  }
};

// Per-dimension scale of the ball: B(s) = {s' : |s'_i - s_i| <= eps * scale_i}, steps scaled
// alike. Empty: 1 for every dimension (PPO's normalized observations); DDPG's raw observations
// are scaled by the per-dimension state std, as in its reference.
using BallScale = std::vector<float>;

// Maximizes the sum of `objective` over the ball around each row of `center` (rows are
// independent: the objective's gradient of the sum is per-row), from options.start, taking
// `steps` steps s <- proj(s + step * sign(grad + noise)), intersected with [clip.first,
// clip.second] when given. Returns the last iterate.
nn::Matrix maximize_in_ball(const nn::Matrix& center, double eps, const BallObjective& objective,
                            const SgldOptions& options, Rng& rng,
                            std::optional<std::pair<float, float>> clip = std::nullopt,
                            const BallScale& scale = {});

// Throws InputError unless `scale` is empty or has `dim` finite entries >= 0.
void check_ball_scale(const BallScale& scale, Eigen::Index dim);

// sum_j (mu_j(s') - mu_j(s))^2 / sigma_j^2 per row: the reference's SA-PPO regularizer and MAD
// objective for a Gaussian policy with state-independent std (twice KL(pi(.|s) || pi(.|s'))).
BallObjective gaussian_mean_divergence(const ObservationMap& mean, nn::Matrix clean_mean,
                                       std::vector<float> log_std);

// -V(s'): the critic attack on a value network (what the reference does for PPO).
BallObjective negative_value(const ObservationMap& value);

// -Q(s, mu(s')) for a critic over [state, action] inputs, at the true states `states`: Algorithm
// 2's corrected critic attack (and Robust Sarsa's, with Q_RS).
BallObjective negative_q_of_policy(const nn::Network& q, const ObservationMap& mean,
                                   nn::Matrix states);

// Deterministic policy a = mu(s): mean_j ((mu_j(s') - mu_j(s)) / scale_j)^2 per row, the MSE
// of the actions divided by the per-dimension action std `action_scale` (empty: 1). The SA-DDPG
// reference's MAD attack and (with scale 1) its SGLD regularizer.
BallObjective action_divergence(const nn::Network& actor, nn::Matrix clean_actions,
                                std::vector<float> action_scale = {});

// Discrete actions, Q network: per row max_{j != y} Q_j(s') - Q_y(s') for the given actions y
// (the clean greedy ones): positive once the perturbation changes the greedy action. The
// SA-DQN reference's PGD regularizer ascends its batch sum.
BallObjective greedy_margin(const nn::Network& q, std::vector<int> actions);

// Cross-entropy of softmax(Q(s')) with the actions y: the PGD attack's loss (SA-DQN reference).
BallObjective q_cross_entropy(const nn::Network& q, std::vector<int> actions);

// PA-AD's directional objective (paad_reference.md section 2): per row
// f(s') = cos(a(s') - a0, d) + ||a(s') - a0||_2, with a the victim's mean action (`actor`), a0
// its clean action and d the row's direction (cosine as PyTorch's, norms floored at 1e-8).
BallObjective paad_direction(const ObservationMap& actor, nn::Matrix clean_actions,
                             nn::Matrix directions);

// The same objective on a Q policy's action distribution p = softmax(Q(s')) (the Atari
// reference's dqn_dir_perturb_fgsm): f(s') = cos(p(s') - p0, d) + ||p(s') - p0||_2, p0 the clean
// distribution, d a direction over the actions.
BallObjective paad_q_direction(const nn::Network& q, nn::Matrix clean_probabilities,
                               nn::Matrix directions);

// softmax per row (the row's max subtracted first): a Q policy's action distribution.
nn::Matrix softmax_rows(const nn::Matrix& values);

// alpha * a + (1 - alpha) * b (RS+MAD: alpha * (-Q) + (1 - alpha) * divergence).
BallObjective blend(BallObjective a, BallObjective b, double alpha);

}  // namespace sa_rl::attacks
