# SA-PPO (sgld) on Walker2d-v3: PPO's settings plus the regularizer; 976 iterations (~2M steps).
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
# SA-PPO (sgld): the state-adversarial regularizer (Algorithm 5), the reference's values.
regularizer: sgld
kappa: 0.1
robust_eps: 0.05        # l-inf, normalized observations; also the evaluation eps of Table 1
robust_eps_ramp: 0.75     # eps ramps from 0 over the first 3/4 of training, per minibatch
sgld_steps: 10            # step size eps_t / 10
sgld_beta: 1.0e-5
robust_detach_log_std: false  # the reference: R also trains log_std (robust_ppo_detach_stdev False)
