<launch>
  <!-- One actor, as a node or as a nodelet; train.launch includes it once per actor. -->
  <arg name="auth" default="true" doc="sign every message and service call with the graph's key (HMAC-SHA256) and refuse what is not signed with it (docs/graph.md, Authentication); false: for debugging only, every node warns that nothing is checked"/>
  <arg name="auth_key_file" default="" doc="the graph's key: a file of 64 hex digits that only its owner may read (mode 600); empty: ROS_HOME/sa_rl/keys/HOST_PORT.key of the master, created on first use; on a graph of several hosts give every host a copy of the same file"/>
  <arg name="env" default="InvertedPendulum-v2" doc="task name"/>
  <arg name="envs_per_actor" default="4" doc="vectorized env copies"/>
  <arg name="envs" default="$(arg envs_per_actor)" doc="the same (train.launch passes its choice here)"/>
  <arg name="off_policy" default="false" doc="the learner is off-policy (DDPG): mode off_policy"/>
  <arg name="chunk_steps" default="$(eval 16 if off_policy else 64)" doc="env steps per copy in each rollout chunk"/>
  <arg name="steps_per_actor" default="1024" doc="streaming mode: env steps between looks at a newer policy (on-policy actors collect what the learner grants them)"/>
  <arg name="seed" default="0" doc="base seed; the actor uses seed + actor_id"/>
  <arg name="actor_id" default="0" doc="actor index (names the node actor&lt;id&gt;)"/>
  <arg name="attack" default="none" doc="attack applied through the perturb service"/>
  <arg name="eps" default="0.0" doc="attack budget"/>
  <arg name="attack_ratio" default="1.0" doc="fraction of the steps attacked (on_policy actors; all copies of a step together)"/>
  <arg name="in_process" default="false" doc="load into the nodelet manager named 'manager'"/>
  <arg name="mode" default="$(eval 'off_policy' if off_policy else 'on_policy')" doc="on_policy (exactly the steps the learner grants this actor per policy version), off_policy (chunks as the learner's step credits allow) or streaming"/>
  <arg name="learner" default="learner" doc="the node that consumes the rollouts: the actor publishes once it is connected"/>
  <arg name="deterministic" default="false" doc="act with the policy's mean (evaluation) instead of sampling"/>
  <arg name="update_filter" default="true" doc="keep updating the observation filter while acting (training); false: frozen"/>
  <arg name="record_simulator_states" default="false" doc="put each step's simulator state (MuJoCo: qpos, qvel) in the rollouts, for exact rendering from a bag"/>
  <arg name="respawn" default="true" doc="restart the actor 1 s after it dies: a new process (new epoch) that the learner grants steps to again"/>
  <arg name="perturb_timeout" default="2.0" doc="seconds a perturb call may take before it is retried with a new client"/>
  <arg name="local_perturb" default="true" doc="call an adversary in the same process (a nodelet in this actor's manager) directly instead of over loopback TCP"/>
  <arg name="perturb_retries" default="3" doc="retries of a failed perturb call; then the actor reports failed and stops (no unperturbed step is published)"/>
  <arg name="victim" default="" doc="adversary training: the victim's checkpoint directory; the actor steps the victim's adversary MDP (its policy is the adversary)"/>
  <arg name="victim_eps" default="0.0" doc="adversary training: the perturbation budget (l-inf, the victim's normalized observations)"/>
  <arg name="victim_kind" default="sa_rl" doc="with victim: how the adversary acts, sa_rl (a perturbation per state dimension, the SA-RL/ATLA adversary) or paad (PA-AD: a direction in the victim's action space, turned into the perturbation by PA-AD's actor)"/>
  <arg name="victim_deterministic" default="true" doc="adversary training: the victim acts with its mean (false: samples)"/>
  <arg name="actor_launch_prefix" default="" doc="a command that runs the actor process (as a node; e.g. test/ros/in_netns.sh: in a network namespace, as on another host); empty: none"/>
  <!-- accepted and ignored so that train.launch can pass all its args -->
  <arg name="algo" default=""/> <arg name="solver" default=""/> <arg name="config_dir" default=""/> <arg name="config" default=""/> <arg name="actors" default=""/>
  <arg name="steps_per_iteration" default=""/> <arg name="iterations" default=""/> <arg name="record" default=""/>
  <arg name="out_dir" default=""/> <arg name="resume" default=""/> <arg name="cert_eps" default=""/> <arg name="exit_when_done" default=""/>
  <arg name="checkpoint" default=""/> <arg name="episodes" default=""/> <arg name="bag" default=""/> <arg name="out" default=""/>
  <arg name="checkpoint_every" default=""/> <arg name="total_steps" default=""/> <arg name="ddpg_eps" default=""/> <arg name="every" default=""/>

  <arg name="actor_seed" value="$(eval int(arg('seed')) + int(arg('actor_id')))"/>
  <node pkg="$(eval 'nodelet' if in_process else 'sa_rl')" type="$(eval 'nodelet' if in_process else 'actor_node')"
        args="$(eval 'load sa_rl/Actor manager' if in_process else '')" name="actor$(arg actor_id)" output="screen"
        respawn="$(arg respawn)" respawn_delay="1" launch-prefix="$(eval '' if in_process else actor_launch_prefix)">
    <param name="auth" value="$(arg auth)"/>
    <param name="auth_key_file" value="$(arg auth_key_file)"/>
    <param name="env" value="$(arg env)"/>
    <param name="envs" value="$(arg envs)"/>
    <param name="chunk_steps" value="$(arg chunk_steps)"/>
    <param name="steps_per_version" value="$(arg steps_per_actor)"/>
    <param name="seed" value="$(arg actor_seed)"/>
    <param name="actor_id" value="$(arg actor_id)"/>
    <param name="attack" value="$(arg attack)"/>
    <param name="eps" value="$(arg eps)"/>
    <param name="attack_ratio" value="$(arg attack_ratio)"/>
    <param name="mode" value="$(arg mode)"/>
    <param name="learner" value="$(arg learner)"/>
    <param name="deterministic" value="$(arg deterministic)"/>
    <param name="update_filter" value="$(arg update_filter)"/>
    <param name="perturb_timeout" value="$(arg perturb_timeout)"/>
    <param name="perturb_retries" value="$(arg perturb_retries)"/>
    <param name="local_perturb" value="$(arg local_perturb)"/>
    <param name="record_simulator_states" value="$(arg record_simulator_states)"/>
    <param name="victim" value="$(arg victim)"/>
    <param name="victim_eps" value="$(arg victim_eps)"/>
    <param name="victim_deterministic" value="$(arg victim_deterministic)"/>
    <param name="victim_kind" value="$(arg victim_kind)"/>
  </node>
</launch>
