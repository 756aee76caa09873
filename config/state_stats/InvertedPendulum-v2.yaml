# state_stats --checkpoint out/table2/runs/ddpg_pendulum_seed0/best --env InvertedPendulum-v2 --episodes 50 --seed 0: 50000 states, mean return 1000
# (the model selected from `reproduce_table2.sh --envs InvertedPendulum-v2 --agents ddpg --seeds 0`, 100k-step schedule)
state_mean: [0.13459, -0.00197761, 0.00224715, 0.00184468]
state_std: [0.054399, 0.0847512, 0.418686, 0.73168]
action_std: [0.550396]
