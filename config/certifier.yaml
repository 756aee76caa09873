# Parameters of the certifier node (private namespace ~).
kind: kl            # kl (Gaussian policy KL upper bound), action (l2 bound on the action change), dqn
method: crown-ibp   # ibp, crown-ibp, crown or alpha-crown
alpha_iterations: 20  # alpha-crown: Adam steps on the relaxation (0: crown)
eps: 0.075          # l-inf radius in normalized observation space
num_states: 256     # the most recent policy observations certified for each policy version
