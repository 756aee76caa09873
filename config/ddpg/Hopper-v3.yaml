# DDPG on Hopper-v3: the reference's settings (huanzhang12/SA_DDPG config/Hopper_vanilla.json,
# defaults.json); no regularizer (the reference's vanilla configs enable one: see docs/architecture.md, "DDPG and SA-DDPG").
hidden: [400, 300]        # actor ReLU + tanh, critic on concat(state, action)
actor_lr: 1.0e-4
critic_lr: 1.0e-4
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
# state std and action std: config/state_stats/Hopper-v3.yaml, computed by
# state_stats --checkpoint out/table2/runs/ddpg_hopper_seed0/best --env Hopper-v3 --episodes 50 --seed 0: 50000 states, mean return 3532.86
# (the model selected from `reproduce_table2.sh --envs Hopper-v3 --agents ddpg --seeds 0`, the full 2M-step schedule: version 9549 at 1.92M steps)
state_std: [0.185313, 0.107983, 0.195042, 0.260186, 0.63006, 0.655394, 1.56007, 1.35269, 2.57236, 3.1283, 5.82227]
action_std: [0.681797, 0.70945, 0.802644]
