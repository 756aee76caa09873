# state_stats --checkpoint out/table2/runs/ddpg_hopper_seed0/best --env Hopper-v3 --episodes 50 --seed 0: 50000 states, mean return 3532.86
# (the model selected from `reproduce_table2.sh --envs Hopper-v3 --agents ddpg --seeds 0`, the full 2M-step schedule: version 9549 at 1.92M steps)
state_mean: [1.42536, -0.0304958, -0.213478, -0.222376, 0.10563, 2.53306, 0.0476971, -0.0145335, -0.0365884, -0.0380786, -0.104669]
state_std: [0.185313, 0.107983, 0.195042, 0.260186, 0.63006, 0.655394, 1.56007, 1.35269, 2.57236, 3.1283, 5.82227]
action_std: [0.681797, 0.70945, 0.802644]
