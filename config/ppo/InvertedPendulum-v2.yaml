# PPO on InvertedPendulum-v2: the reference settings (see docs/architecture.md, "PPO (core)") with a shorter
# iteration; what `./sarl demo` and the graph's tests train.
steps_per_iteration: 1024
epochs: 10
minibatches: 16
gamma: 0.99
gae_lambda: 0.95
clip: 0.2
value_clip: 0.2
policy_lr: 3.0e-4
value_lr: 2.5e-4
anneal_lr: true
hidden: [64, 64]
activation: tanh
reward_normalization: true  # divide by the running std of the discounted return
reward_clip: 10.0
observation_clip: 10.0
