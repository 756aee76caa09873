# The current policy, latched by the learner after every iteration.
std_msgs/Header header
uint64 version                 # increases by one per learner iteration
string algorithm               # "ppo", ...
NetworkParams policy           # Gaussian policies: the mean network
float32[] log_std              # Gaussian policies: state-independent log std, one per action
NetworkParams value            # the value (or Q) network; empty architecture if none
ObservationFilterState observation_filter
