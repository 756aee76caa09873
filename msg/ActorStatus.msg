# An actor's heartbeat (2 Hz): the learner grants on-policy steps to the actors it hears from.
std_msgs/Header header
uint32 actor_id
uint64 actor_epoch             # drawn when the actor process starts (Rollout.actor_epoch)
uint32 envs                    # env copies: grants are multiples of it
uint32 chunk_steps             # steps per copy per Rollout: off-policy step credits come in envs * chunk_steps
uint64 learner_epoch           # of the policy it acts on (0: none yet)
uint64 policy_version
uint64 env_steps               # stepped since the start
string state                   # "waiting", "collecting" or "failed"
string error                   # why it failed ("" otherwise)
Auth auth                      # last: the signature over everything above (Auth.msg)
