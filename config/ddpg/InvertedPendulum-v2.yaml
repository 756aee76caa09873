# DDPG on InvertedPendulum-v2: the reference's settings (huanzhang12/SA_DDPG config/InvertedPendulum_vanilla.json,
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
# state std and action std: config/state_stats/InvertedPendulum-v2.yaml, computed by
# state_stats --checkpoint out/table2/runs/ddpg_pendulum_seed0/best --env InvertedPendulum-v2 --episodes 50 --seed 0: 50000 states, mean return 1000
# (the model selected from `reproduce_table2.sh --envs InvertedPendulum-v2 --agents ddpg --seeds 0`, 100k-step schedule)
state_std: [0.054399, 0.0847512, 0.418686, 0.73168]
action_std: [0.550396]
