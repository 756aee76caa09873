#pragma once

// DQN and SA-DQN as the SA-DQN reference (chenhongge/SA_DQN) has them, on MinAtar's network:
// conv 16@3x3 -> ReLU -> a dueling head whose value and advantage streams have `hidden` units
// each, Q = V + A - mean(A); Huber TD loss weighted by prioritized replay's importance weights,
// Adam, a hard target copy every target_update updates, epsilon-greedy on the actor side.
// SA-DQN adds kappa * the reference's hinge on the margins Q_y - Q_j (y the clean greedy action)
// over the l-inf box of radius eps clipped to [0, 1]: bounded below by beta-mixed CROWN-IBP -> IBP
// (convex), or maximized by PGD (pgd). No ROS: the learner node calls this.
//
// The dueling head is trained in its own parameters (w_v, b_v, W_a, b_a) and published as the
// equivalent plain network conv -> dense(2 hidden, ReLU) -> dense(actions) whose last layer is
// [1 w_v^T, C W_a] (C = I - 11^T / n), so the adversary, the certifier, the bounds and the
// checkpoints see one ordinary network.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "sa_rl/algorithms/off_policy_keys.h"
#include "sa_rl/algorithms/regularizer.h"
#include "sa_rl/algorithms/replay_buffer.h"
#include "sa_rl/bounds/bounds.h"
#include "sa_rl/common/config.h"
#include "sa_rl/common/rng.h"
#include "sa_rl/common/thread_pool.h"
#include "sa_rl/envs/env.h"
#include "sa_rl/nn/network.h"
#include "sa_rl/nn/optimizer.h"

namespace sa_rl::algorithms {

// The shared settings (OffPolicyConfig) at the SA-DQN reference's values (the constructor):
// batch 32, replay 10^5, 5000 warm-up steps, 5M steps, a policy published every 1000 updates,
// greedy mini-tests every 10^5 steps over 10 episodes, kappa 0.005 and the reference's smoothed
// eps schedule (CROWN-IBP's): 0 before eps_start_steps (1.25M), then alpha (t - t0)^4 over the
// first quarter of eps_ramp_steps (3.33M), linear to robust_eps after.
struct DqnConfig : OffPolicyConfig {
  DqnConfig();
  int conv_channels = 16, kernel = 3;
  int hidden = 128;         // units per stream (dueling) or of the one hidden layer
  bool dueling = true;      // the reference's DuelingCnnDQN
  bool double_dqn = false;  // the reference's active code uses the plain max
  double lr = 1e-4, adam_eps = 1.5e-4;
  double huber_delta = 1.0;
  int64_t target_update = 1000;  // updates between hard target copies
  // epsilon-greedy: epsilon_start until warmup_steps, linear to epsilon_end over
  // epsilon_decay_steps, then linear to epsilon_final at total_steps (the reference decays to 0).
  double epsilon_start = 1.0, epsilon_end = 0.1, epsilon_final = 0.1;
  int64_t epsilon_decay_steps = 100000;
  bool prioritized = true;
  double per_alpha = 0.5, per_beta = 0.4, per_eps = 1e-5;
  using Regularizer = algorithms::Regularizer;  // none, convex or pgd
  Regularizer regularizer = Regularizer::kNone;
  double robust_eps = 0.0;  // l-inf radius in [0, 1] input units
  double hinge_c = 1.0;
  int pgd_steps = 5;  // the PGD regularizer: fixed radius robust_eps, step eps / pgd_steps
  // Where the PGD regularizer's hinge goes: on the batch's summed margin (the reference's code)
  // or on each sample's margin, weighted and averaged as the convex one (the paper's Algorithm 7).
  enum class PgdHinge { kBatchSum, kPerSample };
  PgdHinge pgd_hinge = PgdHinge::kBatchSum;
  // The adversarial-training baseline (actor side): this fraction of behaviour actions is
  // chosen on PGD-perturbed states (adv_train_steps steps at the scheduled eps, cross-entropy).
  double adv_train_ratio = 0.0;
  int adv_train_steps = 10;
  // Threads of one update: the batch is cut into this many shards whose passes (and bounds,
  // PGD searches) run side by side, their gradients summed in shard order. The sums' order
  // (and the PGD starts, drawn per shard) depend on it, so results do too, within rounding.
  int update_threads = 1;

  // Reads the keys present, keeping the defaults for the others. Throws InputError naming the
  // key for an unknown key or a value out of range.
  static DqnConfig from_config(const ConfigNode& node);

  double epsilon_at(int64_t env_steps) const;
  // The regularizer's eps (smoothed schedule) and the bounds' IBP weight eps_t / robust_eps.
  double eps_at(int64_t env_steps) const;
  double ibp_weight_at(int64_t env_steps) const;
  double beta_at(int64_t env_steps) const;  // PER beta: per_beta at warmup_steps -> 1
};

// MinAtar's network over a C x H x W image with `actions` outputs (the published form).
nn::Network make_q_network(const envs::ImageShape& shape, int actions, const DqnConfig& config,
                           Rng& rng);
// The same for flat observations (tests, small tasks): dense(hidden) instead of the conv.
nn::Network make_q_network(int observation_size, int actions, const DqnConfig& config, Rng& rng);

// The dueling head's own parameters and their map onto the plain network's last layer.
class DuelingHead {
 public:
  DuelingHead() = default;
  // Reads the head from `net` (whose last layer must be dense over 2 * hidden inputs):
  // w_v = the mean over actions of the value half, W_a = the advantage half (centred).
  explicit DuelingHead(const nn::Network& net);
  // The training parameters: [body parameters of the network..., w_v, b_v, W_a, b_a].
  size_t size() const { return body_ + 2 * hidden_ + 1 + actions_ * 2 * hidden_ + actions_; }
  void pack(const nn::Network& net, std::vector<float>& train) const;
  // Writes the effective last layer and the body into `net`.
  void unpack(const std::vector<float>& train, nn::Network& net) const;
  // Gradient of the network's parameters -> gradient of the training parameters.
  void pull_back(const std::vector<float>& net_grad, std::vector<float>& train_grad) const;

 private:
  void split(const std::vector<float>& net_values, std::vector<float>& out,
             float value_scale) const;
  size_t body_ = 0, weight_offset_ = 0, bias_offset_ = 0;
  int hidden_ = 0, actions_ = 0;
  std::vector<float> head_;  // w_v, b_v, W_a, b_a of the head as last packed
};

struct DqnStats {
  double td_loss = 0, q_mean = 0, regularizer = 0, robust_eps = 0, regularizer_seconds = 0;
  std::vector<double> priorities;  // new raw priorities of the batch's slots
};

// SA-DQN's regularizer as a tape node (parameter gradients into `grad` on backward):
// convex: mean_i w_i max(max_j ub_ij(Q_j - Q_y), -c) over the box; pgd with the batch-sum hinge:
// the reference's max(sum_i margin_i(s_adv), -c) * mean_i w_i; pgd per sample:
// mean_i w_i max(margin_i(s_adv), -c). `weights` empty: all ones.
nn::Var<float> sa_dqn_regularizer(nn::Tape<float>& t, const nn::Network& q,
                                  const nn::Matrix& states, const std::vector<int>& greedy,
                                  const nn::Matrix& weights, double eps, double ibp_weight,
                                  const DqnConfig& config, Rng& rng, std::vector<float>* grad);
// The PGD regularizer's search: s_adv by the shared inner maximization of the greedy margin at
// radius robust_eps, clipped to [0, 1].
nn::Matrix sa_dqn_pgd_states(const nn::Network& q, const nn::Matrix& states,
                             const std::vector<int>& greedy, const DqnConfig& config, Rng& rng);
// margin_i = max_{j != y_i} Q_j(s_i) - Q_{y_i}(s_i) per row of `states` (an n x 1 node).
nn::Var<float> greedy_margins(nn::Tape<float>& t, const nn::Network& q, const nn::Matrix& states,
                              const std::vector<int>& greedy, std::vector<float>* grad);

class DqnLearner {
 public:
  // shape.is_image(): the conv network; otherwise a dense network over observation_size.
  DqnLearner(const envs::ImageShape& shape, int observation_size, int actions,
             const DqnConfig& config, uint64_t seed);
  // One Adam step on the batch (weights: PER's importance weights, empty for uniform), the
  // target copied every target_update updates.
  DqnStats update(const TransitionBatch& batch, const nn::Matrix& weights, int64_t env_steps);
  const nn::Network& q() const { return q_; }
  const nn::Network& target_q() const { return target_; }
  const DqnConfig& config() const { return config_; }
  Rng& rng() { return rng_; }  // PGD's starts (checkpoints)
  int64_t updates() const { return updates_; }
  void restore(const nn::Network& q, const nn::Network& target, int64_t updates);
  nn::Adam& optimizer() { return opt_; }
  const nn::Adam& optimizer() const { return opt_; }
  // The training parameters and their map (tests).
  const std::vector<float>& training_parameters() const { return train_; }

 private:
  DqnConfig config_;
  Rng rng_;
  nn::Network q_, target_;
  DuelingHead head_;
  std::vector<float> train_, net_grad_, train_grad_;
  nn::Adam opt_;
  int64_t updates_ = 0;
  std::unique_ptr<ThreadPool> pool_;  // update_threads > 1
  std::vector<std::vector<float>> shard_grads_;
};

// TD targets r + gamma (1 - done) Q_target(s', a'), a' = argmax Q_target (plain) or argmax Q
// (double DQN).
nn::Matrix dqn_targets(const nn::Network& q, const nn::Network& target, const TransitionBatch& b,
                       double gamma, bool double_dqn);

// Greedy actions of a Q network per row.
std::vector<int> greedy_actions(const nn::Network& q, const nn::Matrix& states);

}  // namespace sa_rl::algorithms
