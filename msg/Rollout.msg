# One chunk of T steps of N env copies from one actor. Arrays are row-major: step t, copy i,
# dimension j is at index (t * envs + i) * dim + j.
std_msgs/Header header
uint32 actor_id
uint64 actor_epoch             # the actor process: drawn at start, so a restarted actor is a new stream
uint64 sequence                # chunk number within the actor epoch, from 0 (gaps: lost chunks)
uint64 learner_epoch           # the learner epoch of the policy that acted (PolicyParams.learner_epoch)
uint64 policy_version          # the policy that acted
uint32 steps                   # T
uint32 envs                    # N
uint32 observation_size
uint32 action_size
float32[] observations         # true observations, raw (T*N*obs)
float32[] policy_observations  # what the policy saw: normalized, after the adversary's nu (T*N*obs)
float32[] actions              # T*N*act
float32[] rewards              # T*N
uint8[] terminated             # T*N: the task ended the episode after this step
uint8[] truncated              # T*N: time limit or failed simulation
uint8[] perturbed              # T*N: 1 where the adversary answered for this step (0: clean, no attack)
float32[] log_probs            # T*N, under the acting policy
float32[] values               # T*N, V(s) at collection time
float32[] final_values         # T*N: V of the last observation where truncated, else 0
float32[] last_values          # N: V of the observation after the chunk's last step
float32[] next_observations    # off-policy: the raw observation after each step (the episode's last one where it ended), T*N*obs; empty on-policy
uint32 simulator_state_size    # recorded states (evaluation with ~record_simulator_states): values per step; 0: none
float64[] simulator_states     # T*N*simulator_state_size: the state each raw observation was taken in (MuJoCo: qpos, qvel), for exact rendering
# Recurrent policies (policy_kind recurrent_gaussian): each copy's LSTM state (h, c) before the
# chunk's first step, of the policy's mean and of the value, N*recurrent_hidden each (row-major,
# copy by copy); where the learner's sequences that continue an episode start. 0 / empty otherwise.
uint32 recurrent_hidden
float32[] policy_h
float32[] policy_c
float32[] value_h
float32[] value_c
float32[] episode_returns      # episodes that finished in this chunk
uint32[] episode_lengths
Auth auth                      # last: the signature over everything above (Auth.msg)
