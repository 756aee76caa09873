# PA-AD's director of a fixed victim on Walker2d-v3, trained by PPO on the victim's PA-AD MDP
# (launch/adversary_train.launch kind:=paad): its action is a direction in the victim's action
# space, which PA-AD's actor turns into the perturbation (paad_reference.md sections 1-2). The
# reference's director: 64-64 tanh, std 1 at the start, its own value net and Adam; the only
# learning rates, entropy and clip its README gives (Ant's: 3e-5, 3e-5, 0, 0.4; "the best of a
# grid search", which it does not ship), 976 iterations (~2M steps), annealed. value_clip as the
# reference's vanilla Walker2d-v3 config (Hopper: none).
steps_per_iteration: 2048
epochs: 10
minibatches: 32
gamma: 0.99
gae_lambda: 0.95
clip: 0.4
value_clip: 0.2
policy_lr: 3.0e-5
value_lr: 3.0e-5
anneal_lr: true
hidden: [64, 64]
activation: tanh
initial_log_std: 0.0
entropy_coeff: 0.0
reward_normalization: true  # of the director's reward (the negated task reward)
reward_clip: 10.0
observation_clip: 10.0
