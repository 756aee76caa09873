# The learned ("optimal") adversary of a fixed victim on InvertedPendulum-v2, trained by PPO on the victim's
# adversary MDP (launch/adversary_train.launch): the ATLA reference's adversary settings
# (atla_reference.md section 2: the same network class as the agent, 64-64 tanh, std 1 at the
# start, its own Adam and value net; the middle of its PPO-Hopper grid for the learning rates,
# no entropy bonus, clip 0.2, annealed). 100 iterations (~100k steps): what the graph's adversary test and a quick look use.
steps_per_iteration: 1024
epochs: 10
minibatches: 16
gamma: 0.99
gae_lambda: 0.95
clip: 0.2
value_clip: 0.2
policy_lr: 1.0e-3
value_lr: 1.0e-3
anneal_lr: true
hidden: [64, 64]
activation: tanh
initial_log_std: 0.0
entropy_coeff: 0.0
reward_normalization: true  # of the adversary's reward (the negated task reward); see docs/graph.md, "The learned adversary"
reward_clip: 10.0
observation_clip: 10.0
