# state_stats --checkpoint out/table2/runs/ddpg_reacher_seed0/best --env Reacher-v2 --episodes 50 --seed 0: 2500 states, mean return -4.77583
# (the model selected from `reproduce_table2.sh --envs Reacher-v2 --agents ddpg --seeds 0`, 200k-step schedule)
state_mean: [0.58034, 0.0936676, -0.131316, 0.0381196, -0.0083447, 0.0154998, -0.300588, 0.295843, 0.041777, -0.0063845, 0]
state_std: [0.50109, 0.688015, 0.628388, 0.718616, 0.0881201, 0.0907906, 2.36511, 3.12618, 0.0904808, 0.0489825, 0]
action_std: [0.0930371, 0.0994912]
