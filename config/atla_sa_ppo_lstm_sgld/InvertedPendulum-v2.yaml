# ATLA with LSTM policies and SA-PPO's regularizer on InvertedPendulum-v2 (train.launch
# algo:=atla_sa_ppo_lstm): the Hopper settings with short windows and iterations, for the graph's
# tests and quick looks (no reference run exists for it).
eps: 0.05                 # the adversary's budget, l-inf in the agent's normalized observations
history_length: 16        # shorter than the reference's 100, so that a test's iteration is quick
agent_iterations: 1
adversary_iterations: 1
agent:                    # the reference's hopper LSTM agent: lr 1.0e-3, value lr 1.0e-2, entropy 0.01
  steps_per_iteration: 1024
  epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip: 0.2
  value_clip: 0.2
  policy_lr: 1.0e-3
  value_lr: 1.0e-2
  entropy_coeff: 0.01
  anneal_lr: true
  hidden: [64, 64]        # embedding, LSTM
  reward_normalization: true
  reward_clip: 10.0
  observation_clip: 10.0
  # SA-PPO's regularizer on sequences, as the reference's *_atla_lstm_sappo.json: 2 SGLD steps,
  # kappa 0.3, eps ramping over 1831 of the 2441 iterations.
  regularizer: sgld
  kappa: 0.3
  robust_eps: 0.05
  robust_eps_ramp: 0.75
  sgld_steps: 2
  sgld_beta: 1.0e-5
  robust_detach_log_std: false
adversary:                # the reference's LSTM adversary: lr 1.0e-2, value lr 1.0e-2, entropy 1.0e-3, clip 0.2
  epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip: 0.2
  value_clip: 0.2
  policy_lr: 1.0e-2
  value_lr: 1.0e-2
  entropy_coeff: 1.0e-3
  anneal_lr: true
  hidden: [64, 64]
  initial_log_std: 0.0    # std 1 at the start (the reference does not apply initial_std to it)
  reward_normalization: true  # of the adversary's reward, the negated task reward
  reward_clip: 10.0
  observation_clip: 10.0
