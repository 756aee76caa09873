# Off-policy flow control: actor process actor_ids[k] (epoch actor_epochs[k]) may step until its
# own step count (ActorStatus.env_steps) reaches allowed_steps[k]; the learner raises the credits
# as it updates, so that updates / env steps stays at its ratio (actors that run ahead wait).
std_msgs/Header header
uint64 learner_epoch
uint32[] actor_ids
uint64[] actor_epochs
uint64[] allowed_steps
Auth auth                      # last: the signature over everything above (Auth.msg)
