#pragma once

// Attacks perturb a batch of normalized observations inside the l-inf ball of radius eps. One
// interface, a registry by name; every attack's output is projected onto the ball by
// `perturb_within_budget`, which also reports whether the attack itself stayed inside. The
// gradient attacks share one search, attacks/ball_search.h.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "sa_rl/attacks/ball_search.h"
#include "sa_rl/common/rng.h"
#include "sa_rl/nn/observation_filter.h"
#include "sa_rl/nn/tape.h"

namespace sa_rl::attacks {

// What an attack may know about the agent under attack (all optional; an attack that needs a
// missing one throws InputError saying what it needs).
struct Victim {
  const nn::Network* policy_mean = nullptr;  // Gaussian policy: the mean network
  std::vector<float> log_std;
  const nn::Network* value = nullptr;  // V(s): the critic attack on PPO
  // A recurrent Gaussian policy (ppo_lstm) in place of policy_mean and value: their step at each
  // row's LSTM state before it (the actor's, sent with the request; rows as the batch's).
  const nn::RecurrentNetwork* recurrent_mean = nullptr;
  const nn::RecurrentNetwork* recurrent_value = nullptr;
  nn::LstmState<float> mean_state, value_state;
  // Deterministic policy a = actor(s) (DDPG); when set, the attacks are the SA-DDPG reference's.
  const nn::Network* actor = nullptr;
  const nn::Network* q = nullptr;   // its critic Q(s, a) over [state, action]: the critic attack
  std::vector<float> action_scale;  // per-dimension action std dividing MAD's MSE (empty: 1)
  const nn::Network* rs_critic = nullptr;  // Q_RS(s, a) over [state, action]: RS and RS+MAD
  // Discrete actions (DQN): the Q network whose greedy action is the policy; PGD attacks it.
  const nn::Network* q_policy = nullptr;
  // The learned optimal adversary (attack optimal; Lemma 1's adversary policy as ATLA
  // parameterizes it): a network from the normalized state to one value per dimension, the mean
  // of its Gaussian; the perturbation is eps * scale * hardtanh(mean). Its own observation filter
  // (a PPO-trained adversary normalizes its input again), when given, applies first.
  const nn::Network* adversary = nullptr;
  const nn::ObservationFilter* adversary_filter = nullptr;
  // PA-AD's director (attack paad): a network from the state to a direction in the victim's
  // action space (the mean of its Gaussian), with its own filter when given; PA-AD's actor
  // (paad.h) turns the direction into the perturbation.
  const nn::Network* director = nullptr;
  const nn::ObservationFilter* director_filter = nullptr;
  std::optional<std::pair<float, float>> clip;  // range of (normalized) observations
  BallScale eps_scale;  // the ball's per-dimension scale (empty: 1): DDPG's state std
};

struct AttackOptions {
  SgldOptions search;  // Gaussian policies: steps, step size (0: eps / steps), beta
  // Deterministic policies, as the SA-DDPG reference attacks them: signed steps from a random
  // start in +-step, no noise.
  SgldOptions deterministic_search = {10, 0, 0, SgldOptions::Noise::kConstant,
                                      SgldOptions::Start::kUniformStep};
  double rs_mad_alpha = 0.9;  // RS+MAD: weight of -Q_RS against the divergence term
  // Q policies, as the SA-DQN reference's test-time attack: untargeted l-inf PGD on the
  // cross-entropy with the clean greedy action, K steps of eps / K from a random start in the
  // ball, clipped to the observation range.
  int pgd_steps = 10;
  // PA-AD's actor: its random start's width is eps / paad_start_steps (the reference's
  // attack_steps, 10).
  int paad_start_steps = 10;
};

class Attack {
 public:
  virtual ~Attack() = default;
  virtual const std::string& name() const = 0;
  // Perturbed observations (same shape); may leave the ball (the caller projects).
  virtual nn::Matrix perturb(const nn::Matrix& observations, double eps, const Victim& victim,
                             Rng& rng) const = 0;
};

// The learned adversary's perturbed states: s + eps * scale * hardtanh(u) per entry (u clipped to
// [-1, 1], as the ATLA reference squashes), u its network's output at s (the mean at evaluation,
// a sample while it trains). Inside the ball by construction; `scale` empty: 1. Throws InputError
// on mismatched shapes or a non-finite u.
nn::Matrix squashed_perturbation(const nn::Matrix& observations, const nn::Matrix& u, double eps,
                                 const BallScale& scale);

// none, random, critic, mad, rs, rs_mad, pgd, optimal, paad.
std::vector<std::string> attack_names();
bool is_attack_name(const std::string& name);
// Throws InputError "<where>: unknown attack 'x' (attacks: none, random, ...)" for a name the
// registry does not have: what the nodes check their ~attack parameters with at start.
void check_attack_name(const std::string& name, const std::string& where);
// Throws InputError listing the valid names.
std::unique_ptr<Attack> make_attack(const std::string& name, const AttackOptions& options = {});

struct BudgetedPerturbation {
  nn::Matrix observations;  // within the ball
  long out_of_budget = 0;   // entries the attack put outside the ball (before projection)
};

// Runs the attack and enforces |s'_i - s_i| <= eps * victim.eps_scale_i.
BudgetedPerturbation perturb_within_budget(const Attack& attack, const nn::Matrix& observations,
                                           double eps, const Victim& victim, Rng& rng);

}  // namespace sa_rl::attacks
