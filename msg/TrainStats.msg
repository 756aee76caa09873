# The learner's report of one iteration.
std_msgs/Header header
uint64 iteration
uint64 policy_version
uint64 env_steps               # total so far
float64 steps_per_second       # env steps per wall-clock second over this iteration
float64 mean_return            # of the episodes finished in this iteration (NaN if none)
uint32 episodes
float64 policy_loss            # PPO: the clipped surrogate; DDPG: the actor loss -mean Q(s, mu(s))
float64 value_loss             # PPO: the value loss; DDPG: the critic's TD loss; DQN: the TD (Huber) loss
float64 entropy
float64 approx_kl
float64 clip_fraction
float64 update_seconds         # learner time of the update
float64 sa_regularizer         # SA-PPO: mean of the regularizer R_PPO over the minibatches (0 for PPO)
float64 sa_eps                 # SA-PPO: eps of the last minibatch (the ramp's current value)
float64 sa_seconds             # SA-PPO: seconds of update_seconds spent in the regularized passes
uint32 actors                  # actor processes whose steps this iteration used
uint32 regrants                # times part of this iteration was granted again (dead or stalled actors)
float64 checkpoint_seconds     # training time the previous iteration's checkpoint took (its copy; 0: none)
float64 checkpoint_write_seconds  # the last checkpoint's write, in the background (files, fsync, rename)
# Off-policy (DDPG): one report per published policy version.
uint64 updates                 # learner updates so far
float64 update_ratio           # updates / env steps after the warm-up (the rate limiter's target: updates_per_step)
float64 updates_per_second     # over this report's updates
uint64 replay_size             # transitions held
float64 q_mean                 # mean Q(s, a) over the last batch
# ATLA: the policy this iteration trained, "agent" or "adversary" (its mean_return is the negated
# task return); "" outside ATLA.
string atla_role
Auth auth                      # last: the signature over everything above (Auth.msg)
