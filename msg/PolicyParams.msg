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
string algorithm               # "ppo", ...
NetworkParams policy           # Gaussian policies: the mean network
float32[] log_std              # Gaussian policies: state-independent log std, one per action
NetworkParams value            # the value (or Q) network; empty architecture if none
ObservationFilterState observation_filter
