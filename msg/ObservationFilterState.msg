# The running mean/std observation normalizer (Welford statistics): normalized
# x = clip((x - mean) / (std + 1e-8), -clip, clip), std = sqrt(m2 / (count - 1)).
uint64 count
float64[] mean
float64[] m2
float64 clip
