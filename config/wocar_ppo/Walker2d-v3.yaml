# WocaR-PPO on Walker2d-v3: the reference's config_walker_robust_q_ppo_sgld.json
# (../shared/specs/wocar_reference.md section 3), 976 iterations of 2048 steps
# (train.launch iterations:=976). MLP policy (history_length -1: the reference's LSTM path does
# not run, section 1).
steps_per_iteration: 2048
epochs: 10
minibatches: 32
gamma: 0.99
gae_lambda: 0.95
clip: 0.2
value_clip: 0.2
policy_lr: 0.0004
value_lr: 0.0003
anneal_lr: true
hidden: [64, 64]
activation: tanh
initial_log_std: 0  # initial_std 1
entropy_coeff: 0
reward_normalization: true  # divide by the running std of the discounted return
reward_clip: 10.0
observation_clip: 10.0
# SA-PPO's regularizer, as the reference keeps it (robust_ppo_reg: kappa).
regularizer: sgld
kappa: 0.1
robust_eps: 0.05             # l-inf, normalized observations; also the evaluation eps
robust_eps_ramp: 0.75         # the reference's scheduler: start 1, length 3/4 of training
sgld_steps: 10
sgld_beta: 1.0e-5
robust_detach_log_std: false
# The worst-attack value (section 1): Q_w(s, a), 64-64 tanh, its TD update before the policy's.
q_lr: 0.0004
q_epochs: 10
tau: 0.001
q_hidden: [64, 64]
q_activation: tanh
weight_schedule: exp       # the worst-Q term's weight in the advantage
q_weight: 0.8
worst_eps: 0.01               # the reference's hard-coded radius of the worst-action search
worst_steps: 50
