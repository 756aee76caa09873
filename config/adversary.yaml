# Parameters of the adversary node (private namespace ~).
seed: 0               # seed of the attacks' random stream (integer >= 0)
attack_steps: 10      # steps of the gradient attacks' search (critic, mad, rs, rs_mad, pgd: PGD-K)
attack_step_size: 0.0 # step of the search; 0: eps / attack_steps
sgld_beta: 1.0e-5     # SGLD inverse temperature (gradient noise sqrt(2 / step) * beta)
rs_mad_alpha: 0.9     # RS+MAD: weight of the Robust Sarsa critic term (1 - alpha on the KL term)
rs_critic: ""         # Robust Sarsa critic (network file from rs_train); needed by rs and rs_mad
policy_wait: 0.5      # seconds an answer waits for the policy version its request names (>= 0)
