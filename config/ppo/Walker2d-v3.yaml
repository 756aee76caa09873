# PPO on Walker2d-v3 with the reference implementation's settings (paper_results.md); 976 iterations (~2M steps).
steps_per_iteration: 2048
epochs: 10
minibatches: 32
gamma: 0.99
gae_lambda: 0.95
clip: 0.2
value_clip: 0.2
policy_lr: 4.0e-4
value_lr: 3.0e-4
anneal_lr: true
hidden: [64, 64]
activation: tanh
reward_normalization: true  # divide by the running std of the discounted return
reward_clip: 10.0
observation_clip: 10.0
