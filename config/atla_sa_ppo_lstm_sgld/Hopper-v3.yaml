# ATLA with an LSTM agent and an LSTM adversary on Hopper-v3, atla_sa_ppo_lstm (train.launch algo:=atla_sa_ppo_lstm):
# the reference's atla_lstm_sappo (atla_reference.md sections 1 and 3): embedding 64 (linear), LSTM 64,
# linear output for both policies and their values; full-batch epochs over windows of 100 steps;
# one agent and one adversary iteration per round, 2441 rounds (train.launch iterations:=2441).
# No value clipping, for agent and adversary: every Hopper config of the reference has
# value_clipping false. With 0.2 (the shipped atla_sa_ppo_lstm_hopper_seed0/1, trained before
# this changed) seed 0 gave 2565.1 natural / 969.9 worst; without, 3005.2 / 1663.9
# (docs/results.md, "atla_sa_ppo_lstm on Hopper-v3 without value clipping").
eps: 0.075                # the adversary's budget, l-inf in the agent's normalized observations
history_length: 100       # the reference's HISTORY_LENGTH
agent_iterations: 1
adversary_iterations: 1
agent:                    # the reference's hopper LSTM agent: lr 1.0e-3, value lr 1.0e-2, entropy 0.01
  steps_per_iteration: 2048
  epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip: 0.2
  value_clip: 0.0         # the reference's value_clipping false (Hopper)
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
  robust_eps: 0.075
  robust_eps_ramp: 0.75
  sgld_steps: 2
  sgld_beta: 1.0e-5
  robust_detach_log_std: false
adversary:                # the reference's LSTM adversary: lr 1.0e-2, value lr 1.0e-2, entropy 1.0e-3, clip 0.2
  epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip: 0.2
  value_clip: 0.0         # as the agent's: the reference clips no value on Hopper
  policy_lr: 1.0e-2
  value_lr: 1.0e-2
  entropy_coeff: 1.0e-3
  anneal_lr: true
  hidden: [64, 64]
  initial_log_std: 0.0    # std 1 at the start (the reference does not apply initial_std to it)
  reward_normalization: true  # of the adversary's reward, the negated task reward
  reward_clip: 10.0
  observation_clip: 10.0
