# PA-ATLA-PPO on HalfCheetah-v3 (train.launch algo:=pa_atla_ppo): the agent trained in alternation with
# PA-AD's director, one agent iteration then one director iteration per round, each on a fresh
# rollout; SA-PPO's regularizer on the agent, as the reference's configs/config_halfcheetah_pa_atla_ppo.json
# (../shared/specs/paad_reference.md section 5). 2441 rounds: train.launch iterations:=2441.
# The reference's HalfCheetah agent is an LSTM (history_length 100); this one is its MLP.
adversary_kind: paad
eps: 0.15                # the director's budget, l-inf in the agent's normalized observations
agent_iterations: 1
adversary_iterations: 1
agent:
  steps_per_iteration: 2048
  epochs: 10
  minibatches: 32
  gamma: 0.99
  gae_lambda: 0.95
  clip: 0.2
  value_clip: 0.2
  policy_lr: 0.001
  value_lr: 0.003
  entropy_coeff: 0.0003
  anneal_lr: true
  hidden: [64, 64]
  activation: tanh
  initial_log_std: -0.693147
  reward_normalization: true
  reward_clip: 10.0
  observation_clip: 10.0
  regularizer: sgld
  kappa: 0.03
  robust_eps: 0.15
  robust_eps_ramp: 0.750102
  sgld_steps: 2
  sgld_beta: 1.0e-5
  robust_detach_log_std: false
adversary:                # PA-AD's director: obs -> 64 -> 64 -> a direction per action, tanh
  epochs: 10
  minibatches: 32
  gamma: 0.99
  gae_lambda: 0.95
  clip: 0.2
  value_clip: 0.2
  policy_lr: 0.01
  value_lr: 0.01
  entropy_coeff: 0.0003
  anneal_lr: true
  hidden: [64, 64]
  activation: tanh
  initial_log_std: 0.0    # the director's log std starts at 0 (initial_std is the agent's only)
  reward_normalization: true  # of the director's reward, the negated task reward
  reward_clip: 10.0
  observation_clip: 10.0
