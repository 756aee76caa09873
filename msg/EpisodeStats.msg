# Episodes finished by one actor.
std_msgs/Header header
uint32 actor_id
uint64 policy_version
float64[] returns
uint32[] lengths
Auth auth                      # last: the signature over everything above (Auth.msg)
