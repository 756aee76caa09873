#pragma once

// WocaR-PPO (Liang et al., NeurIPS 2022) as its official code runs it
// (../shared/specs/wocar_reference.md): SA-PPO plus a worst-attack action value Q_w(s, a), the
// value of taking a in s when every later state is perturbed in its eps-ball in the way that
// hurts most. Each iteration, before the policy update:
//
// 1. The worst-Q TD update: q_epochs passes of shuffled minibatches of the iteration's
//    transitions, target r + gamma * not_done * Q_w'(s', a_w) with Q_w' the Polyak-averaged
//    target network (tau after every minibatch) and a_w the worst action the policy can be made
//    to take in s': the action in the policy mean's bound over the l-inf ball of radius
//    worst_eps around s' that minimizes the online Q_w, found by worst_steps signed steps of
//    (ub - lb) / worst_steps from mu(s'), clamped to the bound.
// 2. The policy update: PPO (with SA-PPO's regularizer, as the reference keeps it) on the
//    advantage norm(A) + w(n) * norm(Q_w'(s, a)), w from weight_schedule and q_weight, capped at 1.
//
// One deliberate difference: the reference's bound routine applies tanh once, to the input box,
// and then the affine layers without the activations between them (its module order), which is
// not a bound of the policy. Here the bound is IBP through every layer (bounds::compute_bounds),
// a sound box; reference_style_mean_box reproduces the reference's for comparison
// (docs/graph.md, "WocaR-PPO"). No ROS.

#include <string>
#include <vector>

#include "sa_rl/algorithms/ppo.h"
#include "sa_rl/common/config.h"
#include "sa_rl/common/rng.h"
#include "sa_rl/nn/network.h"
#include "sa_rl/nn/optimizer.h"

namespace sa_rl::algorithms {

// How the worst-Q term's weight grows with the iteration n of T (the reference's schedules).
enum class WorstQSchedule { kConstant, kLinear, kExp, kStage, kStageLinear };
const char* worst_q_schedule_name(WorstQSchedule s);
// constant: W; linear: W n / T; exp: (W n / T)^3; stage: 0 before T / 2, then W; stage-linear:
// W n / S up to S = (W / 0.8) T, then W. Capped at 1.
double worst_q_weight(WorstQSchedule schedule, double q_weight, long n, long total);

struct WocarConfig : PpoConfig {
  double q_lr = 4e-4;
  int q_epochs = 10;
  double tau = 0.001;  // Polyak step of the target after every minibatch
  WorstQSchedule weight_schedule = WorstQSchedule::kLinear;
  double q_weight = 0.8;
  std::vector<int> q_hidden = {64, 64};
  nn::Activation q_activation = nn::Activation::kTanh;
  double worst_eps = 0.01;  // l-inf radius of the worst-action search (normalized states)
  int worst_steps = 50;

  // PpoConfig's keys and these; InputError naming the key for an unknown key or a bad value.
  static WocarConfig from_config(const ConfigNode& node);
};

// What the worst-Q update learns from: one iteration's transitions (rows), states as the policy
// saw them, the actions taken, the rewards after the reward filter and clipping.
struct WorstQTransitions {
  nn::Matrix states, actions, rewards, next_states, not_done;  // rewards, not_done: rows x 1
  Eigen::Index size() const { return states.rows(); }
};

// The transitions of one actor's consecutive chunks (their rewards already filtered, as
// learner_batch leaves them): step t of copy i goes to step t + 1 of the same copy; not_done is
// 0 where the episode ended (terminated or truncated, as the reference's mask), whose next
// state is then the next episode's first. The last step of each copy has no next state here
// and is left out.
WorstQTransitions worst_q_transitions(const std::vector<const StepChunk*>& chunks,
                                      double reward_clip);
WorstQTransitions concatenate(const std::vector<WorstQTransitions>& parts);

// A sound box around the policy mean over the l-inf ball of radius eps around each row of
// `states` (IBP through every layer): lower and upper, rows x actions.
std::pair<nn::Matrix, nn::Matrix> mean_box(const nn::Network& mean, const nn::Matrix& states,
                                           double eps);
// The reference's box (tanh of the input box, then the affine layers alone): not a bound of the
// policy; for the comparison in tests and docs only.
std::pair<nn::Matrix, nn::Matrix> reference_style_mean_box(const nn::Network& mean,
                                                           const nn::Matrix& states, double eps);

// The worst action in mean_box(states, eps) for q (input [state, action]): `steps` signed
// descent steps of (ub - lb) / steps on q from mu(states), clamped to the box.
nn::Matrix worst_actions(const nn::Network& q, const nn::Network& mean, const nn::Matrix& states,
                         double eps, int steps);

class WorstQLearner {
 public:
  WorstQLearner(int observation_size, int action_size, const WocarConfig& config, uint64_t seed);

  struct Stats {
    double loss = 0;        // the last minibatch's TD loss (the reference's log)
    double mean_loss = 0;   // over every minibatch
    double mean_target = 0; // of the TD targets
  };
  // The iteration's TD update with the current (pre-update) policy mean; `progress` in [0, 1]
  // anneals the lr when anneal_lr is set.
  Stats update(const WorstQTransitions& data, const nn::Network& policy_mean, double progress);

  // Q_w'(s, a) of the target network (the policy's advantage term), rows x 1.
  nn::Matrix target_values(const nn::Matrix& states, const nn::Matrix& actions) const;

  const nn::Network& q() const { return q_; }
  const nn::Network& target() const { return target_; }
  nn::Adam& optimizer() { return opt_; }
  const nn::Adam& optimizer() const { return opt_; }
  Rng& rng() { return rng_; }
  const Rng& rng() const { return rng_; }
  // Continues from a checkpoint's networks; InputError if the shapes differ.
  void restore(const nn::Network& q, const nn::Network& target);

 private:
  WocarConfig config_;
  Rng rng_;
  nn::Network q_, target_;
  nn::Adam opt_;
};

}  // namespace sa_rl::algorithms
