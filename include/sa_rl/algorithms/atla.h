#pragma once

// ATLA (alternating training with a learned adversary; atla_reference.md section 3): the agent
// and its learned "optimal" adversary, both trained by PPO, in rounds of agent_iterations agent
// iterations then adversary_iterations adversary iterations, each on a fresh rollout of its own.
// In agent iterations every observation the agent sees is perturbed by a *sample* of the current
// adversary (s + eps * hardtanh(u)), and the agent learns on what it saw; in adversary iterations
// the actors step the current agent's adversary MDP (AdversaryMdp) with the adversary. With a
// regularizer in the agent's config it is ATLA with SA-PPO's regularizer (atla_sa_ppo). With
// adversary_kind paad the adversary is PA-AD's director (PA-ATLA, pa_atla_ppo:
// paad_reference.md section 5): the agent sees PA-AD's actor's perturbation of a sampled
// direction, and the director trains on the agent's PA-AD adversary MDP.

#include <string>

#include "sa_rl/algorithms/policy.h"
#include "sa_rl/algorithms/ppo.h"
#include "sa_rl/algorithms/recurrent_ppo.h"
#include "sa_rl/common/config.h"
#include "sa_rl/common/rng.h"
#include "sa_rl/nn/observation_filter.h"

namespace sa_rl::algorithms {

struct AtlaConfig {
  PpoConfig agent;      // the agent's PPO (and SA regularizer, for atla_sa_ppo)
  PpoConfig adversary;  // the adversary's: its own rates, entropy, clip; the agent's rollout size
  double eps = 0.075;   // the adversary's budget, l-inf in the agent's normalized observations
  int agent_iterations = 1, adversary_iterations = 1;  // per round, the agent's first
  // The adversary: SA-RL's (a perturbation per state entry: ATLA) or PA-AD's director (a
  // direction in the agent's action space, through PA-AD's actor: PA-ATLA).
  AdversaryKind adversary_kind = AdversaryKind::kState;
  // 0: MLP policies. > 0: both policies are recurrent (an LSTM agent and an LSTM adversary, as
  // the reference's atla_lstm_sappo), trained on sequences with this truncation window; each
  // policy's epochs are then full-batch steps (no minibatches) and its hidden sizes are the
  // embedding's and the LSTM's. SA-RL's adversary only.
  int history_length = 0;
  // (In adversary iterations the agent samples its actions, as it does while it trains.)

  // Keys: eps, agent_iterations, adversary_iterations, adversary_kind, history_length, and the
  // maps agent and
  // adversary (PpoConfig keys; the adversary's steps_per_iteration is the agent's, and it trains
  // without a regularizer). Throws InputError naming the key.
  static AtlaConfig from_config(const ConfigNode& node);
};

enum class AtlaRole { kAgent, kAdversary };
const char* atla_role_name(AtlaRole role);  // "agent", "adversary"

// Which policy each PPO iteration ("phase") of an ATLA run trains, and each policy's progress
// through its own iterations (its learning-rate annealing and SA-PPO's eps ramp).
class AtlaSchedule {
 public:
  AtlaSchedule() = default;
  AtlaSchedule(long rounds, int agent_iterations, int adversary_iterations);

  long rounds() const { return rounds_; }
  long phases() const { return rounds_ * (agent_ + adversary_); }
  AtlaRole role(long phase) const;
  // Iterations of `role` in the phases before `phase`.
  long done_before(AtlaRole role, long phase) const;
  long total(AtlaRole role) const {
    return rounds_ * (role == AtlaRole::kAgent ? agent_ : adversary_);
  }
  // done_before / total: what PpoLearner::update takes as progress in `phase`.
  double progress(long phase) const;

 private:
  long rounds_ = 0;
  int agent_ = 1, adversary_ = 1;
};

// PA-ATLA's agent iterations: the director's *sample* d at its own filter's normalization of s
// (frozen), turned by PA-AD's actor (attacks::paad_perturb, the reference's sign) on the agent's
// current mean into s + delta with |delta_i| = eps, clipped to +-clip. The draws (the direction
// and the actor's random start) come from `rng`.
Perturbation sampled_director_perturbation(const GaussianPolicy& director,
                                           const nn::ObservationFilter* director_filter,
                                           const nn::Network& agent_mean, double eps, float clip,
                                           Rng& rng);

// The agent's observations as its adversary shows them while the agent trains: s + eps *
// hardtanh(u), u drawn from the adversary's Gaussian at its own filter's normalization of s
// (frozen), clipped to +-clip (the agent's observation range). The draws come from `rng`.
Perturbation sampled_adversary_perturbation(const GaussianPolicy& adversary,
                                            const nn::ObservationFilter* adversary_filter,
                                            double eps, float clip, Rng& rng);

// The same for an LSTM adversary (atla_ppo_lstm, atla_sa_ppo_lstm): u drawn from it at its LSTM
// state, one row per env copy, which the returned perturbation carries from call to call and
// never resets (as the reference's run_trajectories); a perturbation of other rows starts anew.
Perturbation sampled_recurrent_adversary_perturbation(
    const RecurrentGaussianPolicy& adversary, const nn::ObservationFilter* adversary_filter,
    double eps, float clip, Rng& rng);

}  // namespace sa_rl::algorithms
