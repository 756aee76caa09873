# SA-DDPG (convex) on InvertedPendulum-v2: DDPG's settings (config/ddpg/InvertedPendulum-v2.yaml) plus the regularizer.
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
# SA-DDPG (convex): the regularizer on the actor (huanzhang12/SA_DDPG config/InvertedPendulum_robust.json)
regularizer: convex
kappa: 1
robust_eps: 0.3          # in units of state_std; also the attack and certificate eps of Table 2
eps_start_steps: 1000000  # no regularizer for the first 1M steps
eps_ramp_steps: 500000    # then eps ramps 0 -> robust_eps (convex: CROWN-IBP -> IBP) over 500k
convex_inner: crown-ibp   # the reference's "IBP+backward"
# state std and action std: config/state_stats/InvertedPendulum-v2.yaml, computed by
# state_stats --checkpoint out/table2/runs/ddpg_pendulum_seed0/best --env InvertedPendulum-v2 --episodes 50 --seed 0: 50000 states, mean return 1000
# (the model selected from `reproduce_table2.sh --envs InvertedPendulum-v2 --agents ddpg --seeds 0`, 100k-step schedule)
state_std: [0.054399, 0.0847512, 0.418686, 0.73168]
action_std: [0.550396]
