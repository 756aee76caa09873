#pragma once

// PA-AD's actor (Sun et al., ICLR 2022; paad_reference.md section 2): it turns the director's
// direction d in the victim's action space into a perturbation of the state in the eps-ball, by
// one FGSM step on f(s') = cos(a(s') - a(s), d) + ||a(s') - a(s)|| evaluated at a random start
// s + u, u ~ U(-eps / start_steps, eps / start_steps). The MuJoCo reference steps along
// sign(dL/du) for L = -f, i.e. delta = -eps * sign(df/du): to first order it moves the action
// change *against* d (a director trained through the same mapping learns to emit -d). The
// Atari reference steps the other way. The result is delta itself (not u + delta): each entry
// is +-eps * scale_i, or 0 where the gradient is 0. No ROS.

#include <optional>
#include <utility>

#include "sa_rl/attacks/ball_search.h"
#include "sa_rl/common/rng.h"
#include "sa_rl/nn/network.h"

namespace sa_rl::attacks {

struct PaadActorOptions {
  int start_steps = 10;  // the reference's attack_steps: the random start's width is eps / it
  // kReference: delta = -eps sign(df/du) (the MuJoCo code's); kAlong: +eps sign(df/du).
  enum class Sign { kReference, kAlong };
  Sign sign = Sign::kReference;
};

// Per row of `states` (the victim's view: normalized, or raw with `scale` = the state std) and
// of `directions` (the victim's action dimensions), the perturbed state s + delta with
// |delta_i| = eps * scale_i or 0. `actor` is the victim's mean action network. Throws
// std::invalid_argument for shapes that do not fit.
nn::Matrix paad_perturb(const ObservationMap& actor, const nn::Matrix& states,
                        const nn::Matrix& directions, double eps, const BallScale& scale,
                        const PaadActorOptions& options, Rng& rng);

// The Atari reference's actor for a Q policy (dqn_dir_perturb_fgsm; its DQN director): the
// director's action a has one entry fewer than the victim has actions and d = (a, -sum a), a
// direction along the action simplex. One FGSM step from a zero start on PA-AD's objective of the
// victim's distribution softmax(Q(s')) (ball_search.h's paad_q_direction), taken as the Atari
// code takes it, along the gradient: delta = +eps * scale_i * sign(df/ds'), which to first order
// moves the distribution towards d. Then clipped to `clip` (the observation range) when given.
// Per row of `states` and `director_actions` (num_actions - 1 columns); throws
// std::invalid_argument for shapes that do not fit.
nn::Matrix paad_q_perturb(const nn::Network& q, const nn::Matrix& states,
                          const nn::Matrix& director_actions, double eps, const BallScale& scale,
                          const std::optional<std::pair<float, float>>& clip = std::nullopt);

// (a, -sum a) per row: the Atari director's action as a direction over all the actions.
nn::Matrix simplex_direction(const nn::Matrix& director_actions);

}  // namespace sa_rl::attacks
