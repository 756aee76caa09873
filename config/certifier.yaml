# Parameters of the certifier node (private namespace ~).
kind: ""            # "": each policy's own (kl for Gaussian, action for deterministic, dqn for Q networks)
method: crown-ibp   # ibp, crown-ibp, crown or alpha-crown
alpha_iterations: 20  # alpha-crown: Adam steps on the relaxation (0: crown)
eps: 0.075          # l-inf radius in normalized observation space
num_states: 256     # the most recent policy observations certified for each policy version
