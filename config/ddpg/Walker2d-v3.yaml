# DDPG on Walker2d-v3: the reference's settings (huanzhang12/SA_DDPG config/Walker2d_vanilla.json,
# defaults.json); no regularizer (the reference's vanilla configs enable one: see docs/architecture.md, "DDPG and SA-DDPG").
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
# state std and action std: config/state_stats/Walker2d-v3.yaml, computed by
# state_stats --checkpoint /work/runs/table2/runs/ddpg_walker_seed0/best --env Walker2d-v3 --episodes 50 --seed 0: 34454 states, mean return 2963.22
# (the model selected from `reproduce_table2.sh --envs Walker2d-v3 --agents ddpg --seeds 0`, the full 2M-step schedule at 5aacc13: version 4599 at 930k steps, 20-episode mean 3275.0)
state_std: [0.0866908, 0.331557, 0.654303, 0.957672, 0.747435, 0.753714, 0.940159, 0.783867, 1.48027, 0.860809, 4.73405, 5.06103, 6.2184, 5.2556, 6.09757, 6.50567, 5.61843]
action_std: [0.686368, 0.73488, 0.874482, 0.699641, 0.740381, 0.867753]
