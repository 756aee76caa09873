# A certificate of one policy version on a sample of recent states.
std_msgs/Header header
uint64 policy_version
string kind                    # "kl" (Gaussian policy KL upper bound), "action" (deterministic policy: bound on ||pi(s') - pi(s)||_2), "dqn"
string method                  # "ibp", "crown", "crown-ibp"
float64 eps                    # l-inf radius in the policy's input space, per dimension times PolicyParams.eps_scale
uint32 num_states
float64 mean                   # mean over the states of the per-state bound (or the rate for dqn)
float64 median
float64 max
# kind action: means over the states of the bounds on ||pi(s') - pi(s)|| in l1, l2 (= mean), l-inf,
# and of the average output range ||ub - lb||_1 / |A| (the SA-DDPG reference's four figures)
float64 action_l1
float64 action_l2
float64 action_linf
float64 action_range
Auth auth                      # last: the signature over everything above (Auth.msg)
