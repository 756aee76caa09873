# ATLA-PPO with SA-PPO's regularizer (SGLD) on InvertedPendulum-v2 (algo:=atla_sa_ppo), for the graph's tests and a
# quick look: the agent and its learned adversary trained by PPO in alternation, one agent iteration then one adversary iteration per round, each on a
# fresh rollout; PPO's pendulum settings (config/ppo/InvertedPendulum-v2.yaml) for both, the
# adversary with the Hopper adversary's rates.
eps: 0.3                  # the adversary's budget, l-inf in the agent's normalized observations
agent_iterations: 1
adversary_iterations: 1
agent:
  steps_per_iteration: 1024
  epochs: 10
  minibatches: 16
  gamma: 0.99
  gae_lambda: 0.95
  clip: 0.2
  value_clip: 0.2
  policy_lr: 3.0e-4
  value_lr: 2.5e-4
  entropy_coeff: 0.0
  anneal_lr: true
  hidden: [64, 64]
  activation: tanh
  reward_normalization: true
  reward_clip: 10.0
  observation_clip: 10.0
  regularizer: sgld       # SA-PPO's, as config/sa_ppo_sgld/Hopper-v3.yaml at the pendulum's eps
  kappa: 0.1
  robust_eps: 0.3
  robust_eps_ramp: 0.75
  sgld_steps: 10
  sgld_beta: 1.0e-5
adversary:
  epochs: 10
  minibatches: 16
  gamma: 0.99
  gae_lambda: 0.95
  clip: 0.2
  value_clip: 0.2
  policy_lr: 3.0e-3
  value_lr: 3.0e-5
  entropy_coeff: 0.0
  anneal_lr: true
  hidden: [64, 64]
  activation: tanh
  initial_log_std: 0.0    # std 1 at the start (the reference does not apply initial_std to it)
  reward_normalization: true  # of the adversary's reward, the negated task reward
  reward_clip: 10.0
  observation_clip: 10.0
