# PPO with an LSTM policy on InvertedPendulum-v2: a short iteration and window, for the graph's
# tests and quick looks (no reference run exists for it).
steps_per_iteration: 1024
epochs: 10                # each one full-batch step (minibatches do not apply)
history_length: 16        # shorter than the reference's 100, so that an iteration of a test is quick
gamma: 0.99
gae_lambda: 0.95
clip: 0.2
value_clip: 0.2
policy_lr: 1.0e-3
value_lr: 1.0e-2
entropy_coeff: 0.0
anneal_lr: true
hidden: [64, 64]          # embedding (linear, no activation), LSTM
reward_normalization: true  # divide by the running std of the discounted return
reward_clip: 10.0
observation_clip: 10.0
