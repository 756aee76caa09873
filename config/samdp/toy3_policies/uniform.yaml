# (p11, p21, p31) = (0.5, 0.5, 0.5): the adversary has no power over it
policy:
  S1: [0.5, 0.5]
  S2: [0.5, 0.5]
  S3: [0.5, 0.5]
