# The current policy, latched by the learner after every iteration.
std_msgs/Header header
uint64 version                 # increases by one per learner iteration (within a learner epoch)
uint64 learner_epoch           # drawn when the learner process starts: a new epoch may restart versions lower
# On-policy grants of this version: actor share_actor_ids[k] (process share_actor_epochs[k]) collects
# share_steps[k] steps for grant share_grants[k], once. A version's grants only grow (a dead actor's
# remainder is granted again); an actor without a grant waits. Empty: no grants (evaluation).
uint32[] share_actor_ids
uint64[] share_actor_epochs
uint32[] share_grants
uint32[] share_steps
string algorithm               # the run's algorithm as state.json names it: "ppo", "sa_ppo_sgld", "atla_ppo", "ddpg", "sa_dqn_pgd", ...
string policy_kind             # "gaussian", "deterministic" (DDPG) or "q_network" (DQN): how `policy` acts (the registry's)
NetworkParams policy           # Gaussian policies: the mean network; deterministic (DDPG): the actor
float32[] log_std              # Gaussian policies: state-independent log std, one per action; empty: deterministic
NetworkParams value            # the value network V(s), or the critic Q(s, a) over [state, action]; empty architecture if none
ObservationFilterState observation_filter   # empty: the policy sees raw observations (DDPG)
float32[] eps_scale            # the perturbation ball |s'_i - s_i| <= eps * eps_scale[i] (DDPG: the state std); empty: 1
float32[] action_scale         # per-dimension action std that MAD divides by; empty: 1
# Off-policy exploration (DDPG actors): uniform random actions while warmup is set, otherwise the
# actor's action plus Ornstein-Uhlenbeck noise (theta, sigma, dt; restarted per episode), clipped.
bool warmup
float64 ou_theta
float64 ou_sigma
float64 ou_dt
# Discrete actions (DQN actors; the policy is a Q network): the greedy action, uniformly random
# with probability epsilon. adv_ratio > 0 (the adversarial-training baseline): that fraction of
# behaviour actions is greedy on a PGD-perturbed observation (adv_steps steps, radius adv_eps).
float64 epsilon
float64 adv_ratio
float64 adv_eps
int32 adv_steps
# ATLA (algorithm atla_ppo, atla_sa_ppo, pa_atla_ppo): which policy this version trains, "agent" (the actors act
# with `policy`, each observation perturbed by a sample of the adversary) or "adversary" (they step
# the adversary MDP of `policy` with the adversary); "" outside ATLA. The adversary: a Gaussian over
# the agent's normalized observations (its mean network, log std, own filter) and its value
# network; atla_eps its budget (l-inf, the agent's normalized observations).
string atla_role
NetworkParams atla_adversary
float32[] atla_adversary_log_std
ObservationFilterState atla_adversary_filter
NetworkParams atla_adversary_value
float64 atla_eps
# What atla_adversary's action is: "sa_rl" (one perturbation entry per observation entry, ATLA)
# or "paad" (PA-ATLA: PA-AD's director, a direction in the agent's action space that PA-AD's
# actor turns into the perturbation); "" (older messages): sa_rl.
string atla_adversary_kind
Auth auth                      # last: the signature over everything above (Auth.msg)
