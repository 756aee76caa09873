# DDPG on Walker2d-v3: the reference's settings (huanzhang12/SA_DDPG config/Walker2d_vanilla.json,
# defaults.json); no regularizer (the reference's vanilla configs enable one: see README).
hidden: [400, 300]        # actor ReLU + tanh, critic on concat(state, action)
actor_lr: 1.0e-4
critic_lr: 1.0e-3
batch_size: 64
gamma: 0.99
tau: 0.001
replay_capacity: 1000000
warmup_steps: 10000       # uniform random actions; updates start once the buffer holds them
updates_per_step: 1.0
total_steps: 2000000
output_init_scale: 1.0e-3
ou_theta: 0.15
ou_sigma: 0.2
ou_dt: 0.01
bootstrap_truncated: false  # the reference stores time limits as terminal
publish_every: 200
regularizer: none
