# DDPG on Reacher-v2: the reference's settings (huanzhang12/SA_DDPG config/Reacher_vanilla.json,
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
# state std and action std: config/state_stats/Reacher-v2.yaml, computed by
# state_stats --checkpoint out/table2/runs/ddpg_reacher_seed0/best --env Reacher-v2 --episodes 50 --seed 0: 2500 states, mean return -4.77583
# (the model selected from `reproduce_table2.sh --envs Reacher-v2 --agents ddpg --seeds 0`, 200k-step schedule)
state_std: [0.50109, 0.688015, 0.628388, 0.718616, 0.0881201, 0.0907906, 2.36511, 3.12618, 0.0904808, 0.0489825, 0]
action_std: [0.0930371, 0.0994912]
