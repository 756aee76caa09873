#pragma once

// PPO on sequences for recurrent policies, as the ATLA reference trains its LSTM agents
// (atla_reference.md section 1; steps.py ppo_step and value_step with HISTORY_LENGTH > 0):
// - the iteration's steps are cut into sequences: per env copy its steps in time order, cut
//   where an episode starts (pack_history); a sequence that starts an episode starts from the
//   zero state, one that continues an episode from the state the actor's network had there;
// - each epoch is one full-batch Adam step: the sequences run side by side in windows of
//   `history_length` steps, the state carried from one window to the next without its gradient
//   (truncated back-propagation through time), each window's loss summed and the whole divided
//   by the number of steps;
// - advantages are normalized over the whole batch first; the entropy bonus is the log std's;
// - SA-PPO's regularizer (config.regularizer sgld; convex is refused, as by the reference) as
//   the reference computes it for LSTM policies (get_state_kl_bound_sgld with not_dones): every
//   step of the batch perturbed at once, each sequence run whole (no windows) on the perturbed
//   observations, the SGLD search ascending the divergence of all means together; kappa times
//   its mean over the steps is added to each epoch's loss, eps ramping per epoch.
// The policy's mean and the value are each a recurrent network (nn/recurrent_network.h:
// embedding, LSTM, linear output), the value trained the same way. No ROS.

#include <string>
#include <vector>

#include "sa_rl/algorithms/ppo.h"
#include "sa_rl/common/config.h"
#include "sa_rl/common/rng.h"
#include "sa_rl/nn/optimizer.h"
#include "sa_rl/nn/recurrent_network.h"

namespace sa_rl::algorithms {

// One iteration's rows cut into sequences. Rows of one stream (env copy) come in time order.
class Sequences {
 public:
  Sequences() = default;
  // `stream_of_row`: each row's stream; `episode_start`: whether the row's step is the first of
  // an episode. Throws std::invalid_argument if the sizes differ or a stream is negative.
  Sequences(const std::vector<int>& stream_of_row, const std::vector<uint8_t>& episode_start);

  int count() const { return static_cast<int>(lengths_.size()); }
  int length() const { return length_; }  // the longest sequence's steps
  int rows() const { return rows_; }      // all steps
  int length_of(int s) const { return lengths_[static_cast<size_t>(s)]; }
  int stream_of(int s) const { return streams_[static_cast<size_t>(s)]; }
  // True if sequence s starts an episode (from the zero state); false: it continues one from
  // its stream's state before its first row.
  bool fresh(int s) const { return fresh_[static_cast<size_t>(s)] != 0; }
  // The batch row of sequence s's step t; -1 past its end.
  int row(int t, int s) const {
    return t < length_ ? rows_at_[static_cast<size_t>(t) * lengths_.size() + static_cast<size_t>(s)]
                       : -1;
  }
  // The rows of `m` at step t, one per sequence (count x cols), zeros past a sequence's end.
  nn::Matrix at(const nn::Matrix& m, int t) const;
  // count x 1: 1 where sequence s has a step t, else 0.
  nn::Matrix mask(int t) const;
  // Steps [begin, end) stacked time-major: row (t - begin) * count + s is sequence s's step t
  // (zeros past its end); and the matching mask.
  nn::Matrix stacked(const nn::Matrix& m, int begin, int end) const;
  nn::Matrix stacked_mask(int begin, int end) const;

 private:
  int length_ = 0, rows_ = 0;
  std::vector<int> lengths_, streams_;
  std::vector<uint8_t> fresh_;
  std::vector<int> rows_at_;  // length x count, time-major
};

// A batch for PpoSequenceLearner: PPO's per-step rows and their cut into sequences, with each
// sequence's initial state for the policy and the value (count x hidden; zero rows for fresh
// sequences).
struct SequenceBatch {
  PpoBatch steps;
  Sequences sequences;
  nn::LstmState<float> policy_state, value_state;
};

// The iteration's batch from consecutive chunks of the same env copies, as make_ppo_batch
// makes PPO's (GAE across the chunk boundaries, rewards clipped), cut into sequences: a copy's
// step starts an episode where its previous step ended one; its first sequence continues from
// the states the first chunk recorded (zeros if its episode started there, which is the same).
// Throws std::invalid_argument if the first chunk carries no recurrent states.
SequenceBatch make_sequence_batch(const std::vector<const StepChunk*>& chunks, double gamma,
                                  double lambda, double reward_clip);
// The same over several segments (each consecutive chunks of one actor process), their rows
// in turn: each segment's copies are streams of their own.
SequenceBatch make_sequence_batch(const std::vector<std::vector<const StepChunk*>>& segments,
                                  double gamma, double lambda, double reward_clip);

// ppo_lstm's and sa_ppo_lstm's settings: PPO's (but minibatches: each epoch is one full-batch
// step, as the reference's) and the truncation window.
struct RecurrentPpoConfig : PpoConfig {
  int history_length = 100;  // the reference's HISTORY_LENGTH
  // InputError naming the key for an unknown key, a bad value, or minibatches.
  static RecurrentPpoConfig from_config(const ConfigNode& node);
};

// A Gaussian policy whose mean is a recurrent network of the observations seen so far.
struct RecurrentGaussianPolicy {
  nn::RecurrentNetwork mean;
  std::vector<float> log_std;

  // One step of a batch of env copies (rows) from their `state` (updated): actions ~
  // N(mean, exp(log_std)^2), or the mean with `deterministic`; fills log_prob if given.
  nn::Matrix act(const nn::Matrix& obs, nn::LstmState<float>& state, bool deterministic,
                 Rng& rng, nn::Matrix* log_prob = nullptr) const;
};

class PpoSequenceLearner {
 public:
  // Mean and value: embedding config.hidden[0], LSTM config.hidden[1] (the reference's 64, 64),
  // initialized as the reference's. history_length >= 1: the truncation window.
  PpoSequenceLearner(int observation_size, int action_size, const PpoConfig& config,
                     int history_length, uint64_t seed);

  // config.epochs full-batch steps of the policy and of the value; `progress` in [0, 1] scales
  // the learning rates when anneal_lr is set; the regularizer's eps ramps per epoch from
  // `progress` to `progress + progress_step`. Throws std::invalid_argument on an inconsistent
  // batch.
  PpoStats update(const SequenceBatch& batch, double progress, double progress_step = 0);

  // The policy's loss on `batch` with advantages `advantages` (as update() uses them, already
  // normalized): the surrogate summed over every step, divided by the steps, minus the entropy
  // bonus. With the pointers, adds its gradients into them. For update() and tests.
  double policy_loss(const SequenceBatch& batch, const nn::Matrix& advantages,
                     nn::RecurrentNetwork::Gradients* grads, std::vector<float>* log_std_grad,
                     PpoStats* stats = nullptr) const;
  // The regularizer's inner maximization: the batch's observations perturbed within eps (each
  // entry, clipped to +-observation_clip) to maximize the summed divergence of the policy's
  // means from the clean ones, by the shared SGLD search (attacks/ball_search.h).
  nn::Matrix worst_observations(const SequenceBatch& batch, double eps, Rng& rng) const;
  // The regularizer at `perturbed` (one row per batch row): the mean over the steps of
  // sum_j (mu_j(perturbed) - mu_j(clean))^2 / sigma_j^2, every sequence run whole from its
  // initial state; the clean means are constants (detached, as the reference's). With the
  // pointers, adds its gradients into them (log_std's unless robust_detach_log_std).
  double regularizer(const SequenceBatch& batch, const nn::Matrix& perturbed,
                     nn::RecurrentNetwork::Gradients* grads, std::vector<float>* log_std_grad) const;
  // The value's loss (clipped as config.value_clip says, summed over steps / steps).
  double value_loss(const SequenceBatch& batch, nn::RecurrentNetwork::Gradients* grads) const;

  void restore(const RecurrentGaussianPolicy& policy, const nn::RecurrentNetwork& value);
  // The optimizers in the order of optimizer_names(): the mean's embedding, LSTM and output,
  // the log std, the value's embedding, LSTM and output.
  std::vector<nn::Adam*> optimizers();
  std::vector<const nn::Adam*> optimizers() const;
  static const std::vector<std::string>& optimizer_names();
  const RecurrentGaussianPolicy& policy() const { return policy_; }
  const nn::RecurrentNetwork& value_function() const { return value_; }
  int history_length() const { return history_; }
  const PpoConfig& config() const { return config_; }
  Rng& rng() { return rng_; }
  const Rng& rng() const { return rng_; }

 private:
  PpoConfig config_;
  int history_;
  Rng rng_;
  RecurrentGaussianPolicy policy_;
  nn::RecurrentNetwork value_;
  // Adam per part: embedding, LSTM, output (policy mean, then value), and the log std. Adam is
  // per coordinate, so this is the reference's one Adam per network.
  std::vector<nn::Adam> policy_opt_, value_opt_;
  nn::Adam log_std_opt_;
};

}  // namespace sa_rl::algorithms
