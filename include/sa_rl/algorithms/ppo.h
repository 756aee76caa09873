#pragma once

// PPO (clipped surrogate, separate value network, GAE, minibatch Adam) as in the reference
// implementation, and the learner's side of its experience (batches, the reward filter). The
// collection that feeds it is collectors.h. No ROS.

#include <algorithm>
#include <array>
#include <functional>
#include <map>
#include <vector>

#include "sa_rl/algorithms/experience.h"
#include "sa_rl/algorithms/gae.h"
#include "sa_rl/algorithms/regularizer.h"
#include "sa_rl/bounds/bounds.h"
#include "sa_rl/common/config.h"
#include "sa_rl/common/rng.h"
#include "sa_rl/envs/vector_env.h"
#include "sa_rl/nn/network.h"
#include "sa_rl/nn/observation_filter.h"
#include "sa_rl/nn/optimizer.h"

namespace sa_rl::algorithms {

struct PpoConfig {
  int steps_per_iteration = 2048;
  int epochs = 10;
  int minibatches = 32;
  double gamma = 0.99;
  double gae_lambda = 0.95;
  double clip = 0.2;
  double value_clip = 0.2;  // <= 0: plain MSE value loss
  double policy_lr = 3e-4;
  double value_lr = 2.5e-4;
  bool anneal_lr = true;  // linear decay to 0 over training
  std::vector<int> hidden = {64, 64};
  nn::Activation activation = nn::Activation::kTanh;
  double initial_log_std = 0.0;
  double entropy_coeff = 0.0;
  double reward_clip = 10.0;
  // Rewards divided by the running std of the discounted return (the reference's RewardFilter,
  // "norm_rewards: returns") before clipping; false: clipping only.
  bool reward_normalization = true;
  double observation_clip = 10.0;
  double max_grad_norm = 0.0;  // <= 0: no clipping

  // SA-PPO (the seed appendix's Algorithm 5): kappa * R_PPO added to the policy loss, with
  // R_PPO = mean over the minibatch of max over B(s) of sum_j (mu_j(s') - mu_j(s))^2 / sigma_j^2
  // (the reference's form: twice the KL), solved by SGLD (a lower bound, attacks/ball_search.h)
  // or bounded by convex relaxation (beta * IBP + (1 - beta) * convex_inner, an upper bound).
  // eps ramps linearly from 0, per minibatch, over the first robust_eps_ramp of training; beta
  // ramps from 0 to 1 with it (the CROWN part fades out, then the bound is IBP's).
  using Regularizer = algorithms::Regularizer;  // none, sgld or convex
  Regularizer regularizer = Regularizer::kNone;
  double kappa = 0.1;
  double robust_eps = 0.075;  // l-inf radius in normalized observation space
  double robust_eps_ramp = 0.75;
  int sgld_steps = 10;  // step size robust_eps_t / sgld_steps
  double sgld_beta = 1e-5;
  bounds::Method convex_inner = bounds::Method::kCrownIbp;  // the reference's "IBP+Backward"
  // false (the reference's configs, ROBUST_PPO_DETACH_STDEV False): the regularizer's gradient
  // reaches log_std too, so it can also shrink the KL by widening sigma; true: sigma is held
  // constant in the regularizer (PPO's surrogate and entropy still train it).
  bool robust_detach_log_std = false;
  // The regularizer's ramp at training progress p in [0, 1]: 0 to 1 linearly over the first
  // robust_eps_ramp of training (1 throughout when robust_eps_ramp is 0); eps is robust_eps times
  // it, and the convex bound's IBP weight is it.
  double robust_ramp(double p) const {
    return robust_eps_ramp > 0 ? std::min(1.0, p / robust_eps_ramp) : 1.0;
  }

  // Reads the keys present in `node` (a YAML map), keeping the defaults for the others. Throws
  // InputError naming the key for an unknown key or a value out of range.
  static PpoConfig from_config(const ConfigNode& node);
  // The checks across keys (minibatches <= steps_per_iteration), naming the key in `node`.
  void check(const ConfigNode& node) const;
};

// PpoConfig's keys (the reader and the allowed-key list), for configs that extend it.
const KeyTable<PpoConfig>& ppo_keys();

struct GaussianPolicy {
  nn::Network mean;
  std::vector<float> log_std;

  // Actions ~ N(mean(obs), exp(log_std)^2); fills log_prob (batch x 1) if given.
  nn::Matrix sample(const nn::Matrix& obs, Rng& rng, nn::Matrix* log_prob) const;
  // The mean action (evaluation); log_prob as for sample.
  nn::Matrix mode(const nn::Matrix& obs, nn::Matrix* log_prob) const;
};

// One iteration's experience, flattened over steps and envs.
struct PpoBatch {
  nn::Matrix observations;  // normalized, as the policy saw them
  nn::Matrix actions;
  nn::Matrix log_probs;   // batch x 1, under the policy that acted
  nn::Matrix values;      // batch x 1, V at collection time
  nn::Matrix advantages;  // batch x 1
  nn::Matrix returns;     // batch x 1
  // batch x 1 or empty: added to the normalized advantages (WocaR-PPO's weighted worst-case
  // value, algorithms/wocar.h).
  nn::Matrix advantage_bonus;
};

struct PpoStats {
  double policy_loss = 0, value_loss = 0, entropy = 0, approx_kl = 0, clip_fraction = 0;
  // SA-PPO: the regularizer's mean value, the eps of the last minibatch, and the seconds spent
  // computing it (search or bounds, forward and backward).
  double regularizer = 0, robust_eps = 0, regularizer_seconds = 0;
};

// SA-PPO's regularizer on a minibatch of normalized states `obs`, recorded on `t` (parameter
// gradients of `policy.mean` into `grad`): the mean over rows of
// sum_j (mu_j(s') - mu_j(s))^2 / sigma_j^2 with sigma = exp(log_std); `log_std` (1 x actions,
// the values of policy.log_std) is a tape parameter or a constant (robust_detach_log_std).
// - SGLD: s' is the state the search finds in B(s); the clean mean `mu` is a constant (the
//   reference detaches it), so the gradient pulls mu(s') toward mu(s) and leaves mu(s) to PPO.
// - Convex: the upper bound of the same over B(s) (IBP weight `beta`); the gradient flows through
//   `mu` too, as in the reference.
nn::Var<float> sa_regularizer(nn::Tape<float>& t, const GaussianPolicy& policy,
                              const nn::Matrix& obs, nn::Var<float> mu, nn::Var<float> log_std,
                              double eps, Regularizer which, double beta, const PpoConfig& config,
                              Rng& rng, std::vector<float>* grad);

class PpoLearner {
 public:
  PpoLearner(int observation_size, int action_size, const PpoConfig& config, uint64_t seed);

  // config.epochs passes of config.minibatches minibatches; `progress` in [0, 1] (the share of
  // training done) scales the learning rates when anneal_lr is set. SA-PPO's eps schedule moves
  // on per minibatch from `progress` to `progress + progress_step` (one iteration's share).
  PpoStats update(const PpoBatch& batch, double progress, double progress_step = 0);

  // SA-PPO's regularizer on a batch of normalized states at radius eps (SGLD: the value at the
  // state found; convex: the upper bound, mixed with IBP weight beta), without gradients; what
  // update() adds, times kappa. For tests and reports.
  double regularizer_value(const nn::Matrix& states, double eps, Regularizer which,
                           double beta = 0);

  // Continues from given networks (a checkpoint); shapes must match.
  void restore(const GaussianPolicy& policy, const nn::Network& value);

  const GaussianPolicy& policy() const { return policy_; }
  const nn::Network& value_function() const { return value_; }
  const PpoConfig& config() const { return config_; }
  Rng& rng() { return rng_; }  // minibatch order and SGLD's draws (checkpoints)
  const Rng& rng() const { return rng_; }
  // The Adam states (policy mean, log std, value), for checkpoints.
  std::array<nn::Adam*, 3> optimizers() { return {&policy_opt_, &log_std_opt_, &value_opt_}; }
  std::array<const nn::Adam*, 3> optimizers() const {
    return {&policy_opt_, &log_std_opt_, &value_opt_};
  }

 private:
  PpoConfig config_;
  Rng rng_;
  GaussianPolicy policy_;
  nn::Network value_;
  nn::Adam policy_opt_, log_std_opt_, value_opt_;
};


// The iteration's batch from consecutive chunks of the same env copies (GAE runs across the
// chunk boundaries), rewards clipped to +-reward_clip.
PpoBatch make_ppo_batch(const std::vector<const StepChunk*>& chunks, double gamma, double lambda,
                        double reward_clip);
// Batches of several actors, one after the other.
PpoBatch concatenate(const std::vector<PpoBatch>& batches);

// The reference's reward filter: per env stream a discounted return G <- gamma G + r, its
// running std over all streams (Welford), and r / (std + 1e-8); G restarts after an episode's
// last step. Streams are (group, copy) pairs, so the learner keeps one per actor process
// (StreamId::group()) and copy.
class RewardScaler {
 public:
  explicit RewardScaler(double gamma = 0.99);
  // Scales chunk.rewards in place, rows in order (step-major), updating the statistics first.
  void apply(uint64_t group, StepChunk& chunk);
  // The group's streams end (a gap in its chunks, or its process is gone): their G restart.
  void forget(uint64_t group);

  struct State {
    uint64_t count = 0;
    double mean = 0, m2 = 0;
    std::vector<std::pair<std::pair<uint64_t, int>, double>> returns;  // ((group, copy), G)
  };
  State state() const;
  void restore(const State& state);
  double std() const { return stats_.count() > 0 ? stats_.std(0) : 0.0; }

 private:
  double gamma_;
  nn::RunningMeanStd stats_{1};
  std::map<std::pair<uint64_t, int>, double> returns_;
};

// The learner's side of one actor's consecutive chunks: their raw observations update `filter`
// and their rewards are scaled (config.reward_normalization, stream group `group`) in chunk
// order, then make_ppo_batch. The learner node and the core-loop benchmark both use it.
PpoBatch learner_batch(std::vector<StepChunk>& chunks, uint64_t group,
                       nn::ObservationFilter& filter, RewardScaler& scaler,
                       const PpoConfig& config);



}  // namespace sa_rl::algorithms
