# A certificate of one policy version on a sample of recent states.
std_msgs/Header header
uint64 policy_version
string kind                    # "kl" (Gaussian policy KL upper bound), "action", "dqn"
string method                  # "ibp", "crown", "crown-ibp"
float64 eps                    # l-inf radius in normalized observation space
uint32 num_states
float64 mean                   # mean over the states of the per-state bound (or the rate for dqn)
float64 median
float64 max
