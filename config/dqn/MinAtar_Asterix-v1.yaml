# DQN on MinAtar/Asterix-v1 (minimal action set, sticky actions 0.1, ramping on): MinAtar's network
# (conv 16@3x3, 128 units) with the SA-DQN reference's dueling head (128-unit streams), its Adam
# (eps 1.5e-4), prioritized replay (alpha 0.5, beta 0.4 -> 1, priorities = weighted Huber + 1e-5)
# and plain-max TD target (its active code is not double DQN); MinAtar's schedule: 5M steps, one
# update per step, 100k replay, learning from 5k, target copy every 1k updates, epsilon 1 -> 0.1
# over 100k steps, then (the reference) linearly to 0 at the end. lr 2.5e-4: MinAtar's step size.
conv_channels: 16
kernel: 3
hidden: 128
dueling: true
double_dqn: false
lr: 2.5e-4
adam_eps: 1.5e-4
batch_size: 32
gamma: 0.99
huber_delta: 1.0
replay_capacity: 100000
warmup_steps: 5000
updates_per_step: 1.0
total_steps: 5000000
target_update: 1000
epsilon_start: 1.0
epsilon_end: 0.1
epsilon_decay_steps: 100000
epsilon_final: 0.0
prioritized: true
per_alpha: 0.5
per_beta: 0.4
per_eps: 1.0e-5
publish_every: 1000
eval_every: 100000     # the reference's model selection: 10 greedy episodes every 100k steps
eval_episodes: 10
