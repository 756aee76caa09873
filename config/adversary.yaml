# Parameters of the adversary node (private namespace ~).
seed: 0      # seed of the attacks' random stream (integer >= 0)
