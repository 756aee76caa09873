<launch>
  <!-- Evaluation of a frozen policy: evaluator (publishes the checkpoint's policy, collects episodes,
       writes summary.json and the bag) + actor + adversary + certifier. The run ends by itself.
       Example: roslaunch sa_rl evaluate.launch checkpoint:=out/run/checkpoint attack:=random eps:=0.075 out:=out/run/eval_random -->
  <arg name="auth" default="true" doc="sign every message and service call with the graph's key (HMAC-SHA256) and refuse what is not signed with it (docs/graph.md, Authentication); false: for debugging only, every node warns that nothing is checked"/>
  <arg name="auth_key_file" default="" doc="the graph's key: a file of 64 hex digits that only its owner may read (mode 600); empty: ROS_HOME/sa_rl/keys/HOST_PORT.key of the master, created on first use; on a graph of several hosts give every host a copy of the same file"/>
  <arg name="checkpoint" doc="checkpoint directory written by the learner (policy.json, value.json, state.json)"/>
  <arg name="env" doc="task name (must be the checkpoint's), e.g. Hopper-v3"/>
  <arg name="attack" default="none" doc="attack applied by the adversary: none, random, critic, mad, rs, rs_mad, pgd, optimal, paad"/>
  <arg name="rs_critic" default="" doc="Robust Sarsa critic (rs_train's output) for the rs and rs_mad attacks"/>
  <arg name="adversary_policy" default="" doc="the learned adversary for the optimal attack: its training checkpoint directory (adversary_train.launch out_dir) or a network file"/>
  <arg name="director_policy" default="" doc="PA-AD's director for the paad attack: its training checkpoint directory (adversary_train.launch kind:=paad out_dir) or a network file"/>
  <arg name="attack_steps" default="10" doc="steps of the gradient attacks' search"/>
  <arg name="rs_mad_alpha" default="0.9" doc="RS+MAD: weight of the critic term"/>
  <arg name="eps" default="0.0" doc="attack budget (l-inf, normalized observations)"/>
  <arg name="episodes" default="50" doc="episodes to evaluate"/>
  <arg name="envs" default="10" doc="env copies stepped together (one batched perturb call per step of all copies); the episodes counted are the first to start, so results do not favour short episodes"/>
  <arg name="seed" default="0" doc="seed of the env resets and of the adversary"/>
  <arg name="deterministic" default="true" doc="act with the policy's mean (as the paper evaluates) instead of sampling"/>
  <arg name="bag" default="" doc="bag file of the attacked rollouts (true and perturbed observations, actions, rewards); empty: none"/>
  <arg name="out" doc="output directory of summary.json"/>
  <arg name="certificate_eps" default="-1" doc="eps of the KL certificate in the summary; negative: eps if > 0, else 0.075"/>
  <arg name="required" default="true" doc="end the whole launch when the evaluator is done (false: only the evaluator exits, as the rostest needs)"/>
  <arg name="in_process" default="false" doc="run the actor and the adversary as nodelets in one manager: each step's perturb call is a direct call (the same answers as over TCP; a crash of either ends both)"/>
  <arg name="certificate_method" default="crown" doc="bound propagation of the certificate: ibp, crown-ibp, crown or alpha-crown (20 iterations)"/>
  <arg name="state_stats" default="" doc="DDPG: a YAML with state_std (and action_std) as state_stats writes; eps is then in units of the state std; empty: the checkpoint's eps_scale"/>

  <!-- Private by default: every node binds loopback unless ROS_IP or ROS_HOSTNAME say otherwise. -->
  <env name="ROS_IP" value="$(optenv ROS_IP 127.0.0.1)"/>
  <arg name="certify_timeout" default="30" doc="seconds to wait for the certify service and then for its answer; past it: certificate null with the reason"/>

  <node pkg="sa_rl" type="evaluator_node" name="evaluator" output="screen" required="$(arg required)">
    <param name="auth" value="$(arg auth)"/>
    <param name="auth_key_file" value="$(arg auth_key_file)"/>
    <param name="checkpoint" value="$(arg checkpoint)"/>
    <param name="env" value="$(arg env)"/>
    <param name="attack" value="$(arg attack)"/>
    <param name="eps" value="$(arg eps)"/>
    <param name="episodes" value="$(arg episodes)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="deterministic" value="$(arg deterministic)"/>
    <param name="bag" value="$(arg bag)"/>
    <param name="out" value="$(arg out)"/>
    <param name="certificate_eps" value="$(arg certificate_eps)"/>
    <param name="certificate_method" value="$(arg certificate_method)"/>
    <param name="certify_timeout" value="$(arg certify_timeout)"/>
    <param name="state_stats" value="$(arg state_stats)"/>
    <param name="command" value="roslaunch sa_rl evaluate.launch checkpoint:=$(arg checkpoint) env:=$(arg env) attack:=$(arg attack) eps:=$(arg eps) episodes:=$(arg episodes) envs:=$(arg envs) seed:=$(arg seed) deterministic:=$(arg deterministic) bag:=$(arg bag) out:=$(arg out) rs_critic:=$(arg rs_critic) adversary_policy:=$(arg adversary_policy) director_policy:=$(arg director_policy) attack_steps:=$(arg attack_steps) rs_mad_alpha:=$(arg rs_mad_alpha) state_stats:=$(arg state_stats) in_process:=$(arg in_process)"/>
  </node>

  <!-- with in_process and an attack: the manager the actor and the adversary load into -->
  <arg name="manager" value="$(eval in_process and attack != 'none')"/>
  <node if="$(arg manager)" pkg="sa_rl" type="nodelet_manager" name="manager" output="screen" required="true"/>

  <include if="$(eval attack != 'none')" file="$(find sa_rl)/launch/adversary.launch">
    <arg name="auth" value="$(arg auth)"/>
    <arg name="auth_key_file" value="$(arg auth_key_file)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="nodelet_manager" value="$(eval 'manager' if manager else '')"/>
    <!-- one process for the whole evaluation in a manager: a crash ends it (failure.json) -->
    <arg if="$(arg manager)" name="respawn" value="false"/>
    <arg name="rs_critic" value="$(arg rs_critic)"/>
    <arg name="adversary_policy" value="$(arg adversary_policy)"/>
    <arg name="director_policy" value="$(arg director_policy)"/>
    <arg name="attack_steps" value="$(arg attack_steps)"/>
    <arg name="rs_mad_alpha" value="$(arg rs_mad_alpha)"/>
  </include>

  <!-- the evaluator takes the first episodes in the order they start, so several copies add no length bias -->
  <include file="$(find sa_rl)/launch/actor.launch">
    <arg name="auth" value="$(arg auth)"/>
    <arg name="auth_key_file" value="$(arg auth_key_file)"/>
    <arg name="env" value="$(arg env)"/>
    <arg name="envs_per_actor" value="$(arg envs)"/>
    <arg name="steps_per_actor" value="$(eval int(envs) * 100)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="actor_id" value="0"/>
    <arg name="attack" value="$(arg attack)"/>
    <arg name="eps" value="$(arg eps)"/>
    <arg name="mode" value="streaming"/>
    <arg name="learner" value="evaluator"/>
    <arg name="deterministic" value="$(arg deterministic)"/>
    <arg name="update_filter" value="false"/>
    <!-- with a bag: the simulator state of every step, so that render_episode draws it exactly -->
    <arg name="record_simulator_states" value="$(eval bag != '')"/>
    <!-- one process for the whole evaluation: a failed actor fails the run (failure.json) -->
    <arg name="respawn" value="false"/>
    <arg name="in_process" value="$(arg manager)"/>
  </include>

  <include file="$(find sa_rl)/launch/certifier.launch">
    <arg name="auth" value="$(arg auth)"/>
    <arg name="auth_key_file" value="$(arg auth_key_file)"/>
  </include>
</launch>
