# SA-PPO with an LSTM policy and value on Walker2d-v3: ppo_lstm's settings and the regularizer.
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
# SA regularizer (sgld) on sequences, as the reference's *_atla_lstm_sappo.json keep it: 2 SGLD
# steps; eps ramps from 0 over 3/4 of the run (its 1831 of 2441 iterations).
regularizer: sgld
kappa: 0.3
robust_eps: 0.05          # l-inf, normalized observations; the evaluation eps of Table 1
robust_eps_ramp: 0.75
sgld_steps: 2
sgld_beta: 1.0e-5
robust_detach_log_std: false
