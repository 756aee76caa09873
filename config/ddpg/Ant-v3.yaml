# DDPG on Ant-v3: the reference's settings (huanzhang12/SA_DDPG config/Ant_vanilla.json,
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
# state std and action std: config/state_stats/Ant-v3.yaml, computed by
# state_stats --checkpoint /work/runs/table2/runs/ddpg_ant_seed0/best --env Ant-v3 --episodes 50 --seed 0: 42207 states, mean return 1867.57
# (the model selected from `reproduce_table2.sh --envs Ant-v3 --agents ddpg --seeds 0`, the full 2M-step schedule at 5aacc13: version 7549 at 1.52M steps, 20-episode mean 2342.9)
state_std: [0.141688, 0.331546, 0.251073, 0.277824, 0.167328, 0.38341, 0.273641, 0.379147, 0.190522, 0.405805, 0.20737, 0.410846, 0.263707, 1.21792, 0.849239, 0.757903, 1.29451, 1.44268, 1.37887, 5.21411, 3.94754, 3.6732, 1.00818, 5.80071, 1.97668, 2.82637, 3.42172, 0, 0, 0, 0, 0, 0, 0.149695, 0.148101, 0.0342595, 0.234426, 0.232166, 0.297301, 0, 0, 0, 0, 0, 0, 0.0522858, 0.0509311, 0.0496812, 0.0574262, 0.0568549, 0.0611271, 0.275624, 0.27765, 0.273707, 0.287359, 0.282478, 0.283285, 0, 0, 0, 0, 0, 0, 0.0549496, 0.0537898, 0.0501426, 0.0616756, 0.0628877, 0.0689258, 0.259008, 0.25631, 0.249826, 0.261658, 0.260447, 0.262343, 0, 0, 0, 0, 0, 0, 0.047876, 0.0482496, 0.0469471, 0.055576, 0.0552053, 0.060471, 0.279975, 0.277737, 0.278486, 0.28855, 0.28436, 0.283888, 0, 0, 0, 0, 0, 0, 0.0609496, 0.0595634, 0.0564821, 0.0687167, 0.068835, 0.0751543, 0.209591, 0.211112, 0.199098, 0.217481, 0.214983, 0.219432]
action_std: [0.364523, 0.428541, 0.483017, 0.478673, 0.404486, 0.369278, 0.512327, 0.337817]
