# (p11, p21, p31) = (0, 0, 0): always A2, circulating S1 -> S2 -> S3
policy:
  S1: [0.0, 1.0]
  S2: [0.0, 1.0]
  S3: [0.0, 1.0]
