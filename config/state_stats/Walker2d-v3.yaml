# state_stats --checkpoint /work/runs/table2/runs/ddpg_walker_seed0/best --env Walker2d-v3 --episodes 50 --seed 0: 34454 states, mean return 2963.22
# (the model selected from `reproduce_table2.sh --envs Walker2d-v3 --agents ddpg --seeds 0`, the full 2M-step schedule at 5aacc13: version 4599 at 930k steps, 20-episode mean 3275.0)
state_mean: [1.04184, -0.553199, -0.492606, -1.50963, 0.393789, -0.904606, -1.01233, 0.262168, 3.30196, -0.0588779, -0.155827, -0.38241, -0.415565, -0.683876, -0.196439, -0.513121, -0.619594]
state_std: [0.0866908, 0.331557, 0.654303, 0.957672, 0.747435, 0.753714, 0.940159, 0.783867, 1.48027, 0.860809, 4.73405, 5.06103, 6.2184, 5.2556, 6.09757, 6.50567, 5.61843]
action_std: [0.686368, 0.73488, 0.874482, 0.699641, 0.740381, 0.867753]
