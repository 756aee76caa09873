# ATLA with an LSTM agent and an LSTM adversary on Walker2d-v3, atla_ppo_lstm (train.launch algo:=atla_ppo_lstm):
# the reference's atla_ppo_lstm (atla_reference.md sections 1 and 3): embedding 64 (linear), LSTM 64,
# linear output for both policies and their values; full-batch epochs over windows of 100 steps;
# one agent and one adversary iteration per round, 2441 rounds (train.launch iterations:=2441).
eps: 0.05                # the adversary's budget, l-inf in the agent's normalized observations
history_length: 100       # the reference's HISTORY_LENGTH
agent_iterations: 1
adversary_iterations: 1
agent:                    # the reference's walker2d LSTM agent: lr 1.0e-3, value lr 3.0e-2, entropy 1.0e-3
  steps_per_iteration: 2048
  epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip: 0.2
  value_clip: 0.2
  policy_lr: 1.0e-3
  value_lr: 3.0e-2
  entropy_coeff: 1.0e-3
  anneal_lr: true
  hidden: [64, 64]        # embedding, LSTM
  reward_normalization: true
  reward_clip: 10.0
  observation_clip: 10.0
adversary:                # the reference's LSTM adversary: lr 3.0e-4, value lr 1.0e-2, entropy 0.0, clip 0.4
  epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip: 0.4
  value_clip: 0.2
  policy_lr: 3.0e-4
  value_lr: 1.0e-2
  entropy_coeff: 0.0
  anneal_lr: true
  hidden: [64, 64]
  initial_log_std: 0.0    # std 1 at the start (the reference does not apply initial_std to it)
  reward_normalization: true  # of the adversary's reward, the negated task reward
  reward_clip: 10.0
  observation_clip: 10.0
