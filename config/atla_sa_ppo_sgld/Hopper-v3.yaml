# ATLA-PPO with SA-PPO's regularizer (SGLD) on Hopper-v3 (train.launch algo:=atla_sa_ppo solver:=sgld): the agent and its learned adversary trained
# by PPO in alternation, one agent iteration then one adversary iteration per round, each on a
# fresh 2048-step rollout (atla_reference.md section 3, config hopper_atla_ppo). The reference runs
# 2441 rounds (~5M agent steps + ~5M adversary steps): train.launch iterations:=2441.
eps: 0.075                # the adversary's budget, l-inf in the agent's normalized observations
agent_iterations: 1
adversary_iterations: 1
agent:                    # hopper_atla_ppo: lr 3e-4, value lr 2.5e-4, entropy 0.01
  steps_per_iteration: 2048
  epochs: 10
  minibatches: 32
  gamma: 0.99
  gae_lambda: 0.95
  clip: 0.2
  value_clip: 0.2         # as config/ppo/Hopper-v3.yaml (the PPO it is compared with)
  policy_lr: 3.0e-4
  value_lr: 2.5e-4
  entropy_coeff: 0.01
  anneal_lr: true
  hidden: [64, 64]
  activation: tanh
  reward_normalization: true
  reward_clip: 10.0
  observation_clip: 10.0
  # SA-PPO's regularizer on the agent, as config/sa_ppo_sgld/Hopper-v3.yaml (the reference's
  # ATLA + SA-Reg is its LSTM variant, with 2 SGLD steps and kappa 0.3; this is the MLP agent).
  regularizer: sgld
  kappa: 0.1
  robust_eps: 0.075
  robust_eps_ramp: 0.75
  sgld_steps: 10
  sgld_beta: 1.0e-5
  robust_detach_log_std: false
adversary:                # hopper_atla_ppo: lr 3e-3, value lr 3e-5, no entropy bonus, clip 0.2
  epochs: 10
  minibatches: 32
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
