#pragma once

// Lemma 1's adversary MDP: for a fixed victim policy pi, the optimal adversary nu is an optimal
// policy of an MDP whose state is the task's (as the victim's frozen filter normalizes it; raw
// for DDPG), whose action a is the perturbation before squashing, and whose reward is the negated
// task reward of pi acting on s + eps * scale * hardtanh(a) (ATLA's learned "optimal" attack).
// Training a PPO agent on this task trains the adversary; attack `optimal` then serves it
// (attacks::squashed_perturbation of its mean).

#include <optional>
#include <memory>
#include <string>

#include "sa_rl/algorithms/checkpoint.h"
#include "sa_rl/algorithms/ppo.h"
#include "sa_rl/algorithms/recurrent_ppo.h"
#include "sa_rl/common/rng.h"
#include "sa_rl/envs/env.h"
#include "sa_rl/samdp/samdp.h"

namespace sa_rl::algorithms {

// AdversaryKind (how the adversary's action becomes the perturbation) is in policy.h.

struct AdversaryTask {
  // Checkpoint directory of the victim: a Gaussian policy with its filter (PPO), a
  // deterministic actor (DDPG) or a Q network (DQN, on a discrete task).
  std::string victim;
  // Budget (> 0): in the victim's normalized observation units (PPO), times its eps_scale per
  // dimension (DDPG: the state std), as the other attacks on it.
  double eps = 0;
  // The victim acts with its mean (the reference's default for adversary training); else samples.
  bool deterministic_victim = true;
  AdversaryKind kind = AdversaryKind::kState;
};

class AdversaryMdp : public envs::Env {
 public:
  // `victim`: a Gaussian policy over `base`'s observations (its filter used frozen), a
  // deterministic actor (raw observations, actions clipped to the task's box), or on a discrete
  // task a Q network (DQN: greedy on the perturbed cells, clipped to [0, 1]; PA-AD's actor is
  // the Atari reference's, attacks::paad_q_perturb).
  AdversaryMdp(std::unique_ptr<envs::Env> base, std::shared_ptr<const PolicySnapshot> victim,
               double eps, bool deterministic_victim, AdversaryKind kind = AdversaryKind::kState);

  const std::string& name() const override { return name_; }
  int observation_size() const override { return base_->observation_size(); }
  // kState: one entry per state dimension; kPolicy: a direction in the victim's action space
  // (a discrete task's: one entry fewer than its actions, a direction along their simplex).
  int action_size() const override;
  Eigen::VectorXd action_low() const override;
  Eigen::VectorXd action_high() const override;
  int max_episode_steps() const override { return base_->max_episode_steps(); }
  const std::vector<std::string>& reward_term_names() const override { return terms_; }
  Eigen::VectorXd simulator_state() const override { return base_->simulator_state(); }
  int simulator_state_size() const override { return base_->simulator_state_size(); }
  Eigen::VectorXd reset(uint64_t seed) override;
  // reward = -(the task's reward); observation: the next state, normalized by the victim's filter.
  envs::StepResult step(const Eigen::VectorXd& action) override;

  // Another victim from now on (ATLA: the agent after its latest iteration), checked as the
  // constructor checks it; an episode under way continues, its state normalized anew.
  void set_victim(std::shared_ptr<const PolicySnapshot> victim);
  // The current observation (the state in the victim's normalization; after set_victim, the new
  // one's).
  const Eigen::VectorXd& observation() const { return state_; }

  // The observation the victim saw at the last step (s + eps * hardtanh(a)).
  const Eigen::VectorXd& last_victim_observation() const { return seen_; }

 private:
  std::unique_ptr<envs::Env> base_;
  std::shared_ptr<const PolicySnapshot> victim_;
  GaussianPolicy policy_;
  // A recurrent victim (ppo_lstm): its policy and its LSTM state in this episode, advanced by
  // what it saw at each step and zeroed at reset.
  std::optional<RecurrentGaussianPolicy> recurrent_;
  nn::LstmState<float> victim_state_;
  double eps_;
  bool deterministic_;
  AdversaryKind kind_;
  std::string name_;
  std::vector<std::string> terms_{"negated_task_reward"};
  Eigen::VectorXd raw_;           // the task's current observation
  Eigen::VectorXd state_, seen_;  // normalized by the victim's filter
  Rng rng_{0}, actor_rng_{0};  // the victim's action noise; PA-AD's actor's random starts
};

// Lemma 1's adversary MDP of a finite SA-MDP and a fixed policy pi, as a task for the same PPO
// code: the observation is the one-hot true state s; the action a has one entry per state and
// shows nu(s) = argmax_{j in B(s)} a_j; the agent draws from pi(.|nu(s)), the SA-MDP moves on
// from s, the reward is -R. Discounting becomes termination (each step ends the episode with
// probability 1 - gamma, so the expected undiscounted return from s is the discounted value:
// train with gamma 1). Episodes start in a uniformly drawn state.
// With kind kPolicy it is PA-AD's version: the action is a direction d over the victim's
// actions, and the actor shows the state of B(s) whose policy moves most along d:
// nu(s) = argmax_{s' in B(s)} <pi(.|s'), d> (the first on ties). Every state an optimal adversary
// shows is reachable so (it minimizes the linear <pi(.|s'), Q(s, .)>: d = -Q(s, .)).
class FiniteAdversaryEnv : public envs::Env {
 public:
  FiniteAdversaryEnv(samdp::Samdp samdp, samdp::Policy policy, int max_episode_steps = 100000,
                     AdversaryKind kind = AdversaryKind::kState);

  const std::string& name() const override { return name_; }
  int observation_size() const override { return samdp_.mdp.num_states; }
  int action_size() const override {
    return kind_ == AdversaryKind::kState ? samdp_.mdp.num_states : samdp_.mdp.num_actions;
  }
  Eigen::VectorXd action_low() const override;
  Eigen::VectorXd action_high() const override;
  int max_episode_steps() const override { return max_steps_; }
  const std::vector<std::string>& reward_term_names() const override { return terms_; }
  Eigen::VectorXd reset(uint64_t seed) override;
  envs::StepResult step(const Eigen::VectorXd& action) override;

  // nu(s) for an action vector: the entry of B(s) with the largest value (kState) or whose
  // policy has the largest inner product with it (kPolicy); the first on ties.
  int shown_state(int s, const Eigen::VectorXd& action) const;

 private:
  samdp::Samdp samdp_;
  samdp::Policy policy_;
  int max_steps_;
  AdversaryKind kind_;
  std::string name_ = "finite SA-MDP adversary";
  std::vector<std::string> terms_{"negated_reward"};
  int state_ = -1, steps_ = 0;
  Rng rng_{0};
};

// Throws InputError unless `victim` can be the victim of `task`'s adversary MDP: a Gaussian
// policy with its filter or a deterministic actor over the task's continuous actions, or a Q
// network over a discrete task's actions.
void check_victim(const envs::Env& task, const PolicySnapshot& victim);

// Reads the victim's checkpoint and checks it against the task (InputError naming what is wrong).
std::shared_ptr<const PolicySnapshot> load_victim(const std::string& env,
                                                  const AdversaryTask& task);

// Env copies for VectorEnv: the task by name (empty task.victim) or its adversary MDP (the
// victim read once, shared by the copies).
envs::EnvFactory task_factory(const std::string& env, const AdversaryTask& task);
// Copies of the adversary MDP of `env` over a victim in memory (ATLA: the current agent).
envs::EnvFactory adversary_factory(const std::string& env,
                                   std::shared_ptr<const PolicySnapshot> victim, double eps,
                                   bool deterministic_victim,
                                   AdversaryKind kind = AdversaryKind::kState);

}  // namespace sa_rl::algorithms
