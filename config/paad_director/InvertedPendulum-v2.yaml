# PA-AD's director of a fixed victim on InvertedPendulum-v2 (launch/adversary_train.launch
# kind:=paad): the settings of config/paad_director/Hopper-v3.yaml with short iterations and the
# learning rates of the SA-RL adversary's pendulum config, so that the graph's test and a quick
# look learn within ~30 iterations of 1024 steps.
steps_per_iteration: 1024
epochs: 10
minibatches: 16
gamma: 0.99
gae_lambda: 0.95
clip: 0.2
value_clip: 0.2
policy_lr: 1.0e-3
value_lr: 1.0e-3
anneal_lr: true
hidden: [64, 64]
activation: tanh
initial_log_std: 0.0
entropy_coeff: 0.0
reward_normalization: true  # of the director's reward (the negated task reward)
reward_clip: 10.0
observation_clip: 10.0
