# PA-AD's director of a fixed DQN victim on MinAtar/Freeway-v1, trained by PPO on the victim's PA-AD
# MDP (launch/adversary_train.launch kind:=paad). As the Atari reference's director
# (code_atari/paad_rl/trainer_adv/dqn_pa_attacker.py): its action is a point of [-1, 1]^(|A|-1),
# completed to the direction (a, -sum a) along the simplex of the victim's actions, which the
# Atari actor turns into one FGSM step from a zero start on softmax(Q) (attacks::paad_q_perturb).
# The reference trains it with ACKTR for 6M steps; here PPO, the director's learner on every
# task, with the MuJoCo director's settings; attack_sweep.py's grid varies the learning rates,
# entropy and clip.
steps_per_iteration: 2048
epochs: 10
minibatches: 32
gamma: 0.99
gae_lambda: 0.95
clip: 0.2
value_clip: 0.0
policy_lr: 3.0e-4
value_lr: 3.0e-4
anneal_lr: true
hidden: [64, 64]
activation: tanh
initial_log_std: 0.0
entropy_coeff: 0.0
reward_normalization: true  # of the director's reward (the negated game score)
reward_clip: 10.0
observation_clip: 10.0
