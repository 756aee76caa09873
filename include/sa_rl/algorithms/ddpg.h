#pragma once

#include <memory>

// DDPG and SA-DDPG as the reference implementation (huanzhang12/SA_DDPG) has them: actor
// [400, 300] ReLU + tanh on raw observations, critic on concat(state, action), last layers
// initialized orthogonal x 1e-3, Adam, one critic then one actor step per update, soft targets.
// SA-DDPG adds kappa * R to the actor loss, R the mean over the batch and action dimensions of
// the squared worst action change over the box |s'_i - s_i| <= eps_t * state_std_i: found by
// SGLD (a lower bound, attacks/ball_search.h) or bounded by convex relaxation (bounds/, an
// upper bound). No ROS: the learner node calls this.

#include <array>
#include <cstdint>
#include <vector>

#include "sa_rl/algorithms/off_policy_keys.h"
#include "sa_rl/algorithms/regularizer.h"
#include "sa_rl/algorithms/replay_buffer.h"
#include "sa_rl/bounds/bounds.h"
#include "sa_rl/common/config.h"
#include "sa_rl/common/rng.h"
#include "sa_rl/common/thread_pool.h"
#include "sa_rl/nn/network.h"
#include "sa_rl/nn/optimizer.h"

namespace sa_rl::algorithms {

// The shared settings (OffPolicyConfig) at the reference's values: batch 64, replay 10^6, 10^4
// warm-up steps, 2M steps, model selection every 10^4 steps over 20 episodes (once eps has
// reached its target, when regularized), kappa 1, no regularizer before 10^6 steps, then eps (and
// the bounds' IBP weight) ramping 0 -> 1 over 5 x 10^5; the convex bound "IBP+backward".
struct DdpgConfig : OffPolicyConfig {
  std::vector<int> hidden = {400, 300};
  double actor_lr = 1e-4, critic_lr = 1e-3;
  double tau = 0.001;
  double output_init_scale = 1e-3;
  double ou_theta = 0.15, ou_sigma = 0.2, ou_dt = 0.01;

  using Regularizer = algorithms::Regularizer;  // none, sgld or convex
  Regularizer regularizer = Regularizer::kNone;
  double robust_eps = 0.0;  // in units of state_std
  int sgld_steps = 5;       // step eps_t * std / sgld_steps
  double sgld_beta = 1e-5;
  // Per-dimension std of states (and actions) of a trained agent: they scale eps for the
  // regularizer, the attacks and the certificate (state_std) and MAD's action MSE (action_std).
  std::vector<float> state_std, action_std;
  // The actor's step (its loss and SA-DDPG's regularizer, the dearest part) in this many shards
  // of the batch on as many threads, their gradients summed into one Adam step: one thread's
  // result within float rounding for DDPG and the convex regularizer; with SGLD each shard draws
  // from a stream of its own (reproducible, not the same draws as one thread's).
  int update_threads = 1;

  // Reads the keys present (YAML map), keeping the defaults for the others. Throws InputError
  // naming the key for an unknown key or a value out of range.
  static DdpgConfig from_config(const ConfigNode& node);
  // Checks what depends on the task's sizes: state_std/action_std lengths (state_std required
  // when regularized). Throws InputError naming the key.
  void check_sizes(int observation_size, int action_size) const;
  // The regularizer's eps and the bounds' IBP weight after `env_steps` steps.
  double eps_at(int64_t env_steps) const;
  double ibp_weight_at(int64_t env_steps) const;
};

// A deterministic policy over raw observations: actions = actor(s) in [-1, 1] (tanh).
nn::Network make_ddpg_actor(int observation_size, int action_size, const DdpgConfig& config,
                            Rng& rng);
// Q(s, a) over [state, action].
nn::Network make_ddpg_critic(int observation_size, int action_size, const DdpgConfig& config,
                             Rng& rng);

struct DdpgStats {
  double critic_loss = 0, actor_loss = 0, q_mean = 0;
  double regularizer = 0, robust_eps = 0, regularizer_seconds = 0;
};

// The SA-DDPG regularizer on raw states: its value as a tape node (parameter gradients into
// `grad` on backward). `clean` is actor(states) on the same tape. SGLD: the states
// sa_ddpg_sgld_states finds, then sgld_action_change there; convex: the bound's form.
nn::Var<float> sa_ddpg_regularizer(nn::Tape<float>& t, const nn::Network& actor,
                                   const nn::Matrix& states, nn::Var<float> clean, double eps,
                                   double ibp_weight, const DdpgConfig& config, Rng& rng,
                                   std::vector<float>* grad);

// SGLD's search (no gradient): per row the state of the box where the action moves most, from
// a random corner of one step, config.sgld_steps signed steps of eps * std / sgld_steps.
nn::Matrix sa_ddpg_sgld_states(const nn::Network& actor, const nn::Matrix& states,
                               const nn::Matrix& clean_actions, double eps,
                               const DdpgConfig& config, Rng& rng);
// mean over rows and action dimensions of (actor(perturbed) - clean)^2, gradients through both.
nn::Var<float> sgld_action_change(nn::Tape<float>& t, const nn::Network& actor,
                                  const nn::Matrix& perturbed, nn::Var<float> clean,
                                  std::vector<float>* grad);

class DdpgLearner {
 public:
  DdpgLearner(int observation_size, int action_size, const DdpgConfig& config, uint64_t seed);

  // One critic step, one actor step (with the regularizer at the schedule of `env_steps`), then
  // both targets move by tau.
  DdpgStats update(const TransitionBatch& batch, int64_t env_steps);
  // R at eps (no gradients): SGLD's value at the state found, convex's upper bound.
  double regularizer_value(const nn::Matrix& states, double eps, DdpgConfig::Regularizer which,
                           double ibp_weight = 1.0);

  const nn::Network& actor() const { return actor_; }
  const nn::Network& critic() const { return critic_; }
  const nn::Network& target_actor() const { return target_actor_; }
  const nn::Network& target_critic() const { return target_critic_; }
  const DdpgConfig& config() const { return config_; }
  Rng& rng() { return rng_; }  // SGLD's draws (checkpoints)
  // Continues from given networks (a checkpoint); shapes must match.
  void restore(const nn::Network& actor, const nn::Network& critic, const nn::Network& target_actor,
               const nn::Network& target_critic);
  std::array<nn::Adam*, 2> optimizers() { return {&actor_opt_, &critic_opt_}; }
  std::array<const nn::Adam*, 2> optimizers() const { return {&actor_opt_, &critic_opt_}; }

 private:
  DdpgConfig config_;
  Rng rng_;
  nn::Network actor_, critic_, target_actor_, target_critic_;
  nn::Adam actor_opt_, critic_opt_;
  std::vector<float> actor_grad_, critic_grad_;
  std::shared_ptr<ThreadPool> pool_;                // update_threads > 1
  std::vector<std::vector<float>> shard_grads_;     // the actor's, per shard
};

// target <- (1 - tau) target + tau source (same layout).
void soft_update(nn::Network& target, const nn::Network& source, double tau);

}  // namespace sa_rl::algorithms
