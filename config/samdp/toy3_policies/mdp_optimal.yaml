# (p11, p21, p31) = (0, 1, 1): optimal in the MDP, worth nothing under the adversary
policy:
  S1: [0.0, 1.0]
  S2: [1.0, 0.0]
  S3: [1.0, 0.0]
