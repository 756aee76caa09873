# PPO with an LSTM policy and value on Walker2d-v3 (the ATLA reference's vanilla_ppo_lstm); the
# reference's Walker2d LSTM agent's learning rates and entropy (atla_reference.md section 3).
steps_per_iteration: 2048
epochs: 10                # each one full-batch step (minibatches do not apply)
history_length: 100       # the reference's HISTORY_LENGTH: the truncation window, in steps
gamma: 0.99
gae_lambda: 0.95
clip: 0.2
value_clip: 0.2
policy_lr: 1.0e-3
value_lr: 3.0e-2
entropy_coeff: 0.001
anneal_lr: true
hidden: [64, 64]          # embedding (linear, no activation), LSTM
reward_normalization: true  # divide by the running std of the discounted return
reward_clip: 10.0
observation_clip: 10.0
