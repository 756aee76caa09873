<launch>
  <!-- The training graph across machines: learner and certifier on this machine (which also runs
       the master), `actors` actors on a second machine reached over ssh. Both machines need the
       package built at the same path and an env loader that sources it; each machine must be
       reachable under the address it advertises (ROS_IP), see docs/graph.md, "Several machines".
       Example: roslaunch sa_rl multihost.launch address:=192.168.1.12 user:=robot
                env_loader:=/home/robot/sa_rl/.build/ws/devel/env.sh env:=Hopper-v3 -->
  <arg name="auth" default="true" doc="sign every message and service call with the graph's key (HMAC-SHA256) and refuse what is not signed with it (docs/graph.md, Authentication); false: for debugging only, every node warns that nothing is checked"/>
  <arg name="auth_key_file" default="" doc="the graph's key, required with auth: a file of 64 hex digits that only its owner may read (mode 600) at this path on both machines (./sarl key PATH makes one; copy it with scp -p)"/>
  <arg name="address" doc="address of the actors' machine (ssh and ROS)"/>
  <arg name="user" default="$(optenv USER root)" doc="ssh user on the actors' machine (default: $USER)"/>
  <arg name="env_loader" doc="on the actors' machine: a script that sets up the ROS environment and execs its arguments (catkin's devel/env.sh)"/>
  <arg name="algo" default="ppo" doc="the learner's on-policy algorithm: ppo, sa_ppo, atla_ppo, atla_sa_ppo, pa_atla_ppo, wocar_ppo, ppo_lstm, sa_ppo_lstm, atla_ppo_lstm or atla_sa_ppo_lstm (the config must be of it)"/>
  <arg name="env" default="InvertedPendulum-v2" doc="task name"/>
  <arg name="config" default="$(find sa_rl)/config/ppo/$(arg env).yaml" doc="PPO YAML file"/>
  <arg name="actors" default="2" doc="number of actors on the remote machine: 1 or 2"/>
  <arg name="envs_per_actor" default="4" doc="vectorized env copies per actor"/>
  <arg name="steps_per_iteration" default="2048" doc="env steps per learner iteration, split evenly over the actors"/>
  <arg name="iterations" default="976" doc="learner iterations"/>
  <arg name="seed" default="0" doc="seed of the learner; actor i uses seed + i"/>
  <arg name="out_dir" default="" doc="checkpoint directory on this machine; empty: none"/>

  <!-- Refused here, before any node starts: each host would otherwise make up a key of its own. -->
  <arg name="key_checked" value="$(eval arg('auth_key_file') if arg('auth_key_file') or not arg('auth') else int('auth_key_file:= refused: required on a graph of two hosts (the same key file at that path on both; ./sarl key PATH makes one), or auth:=false'))"/>
  <arg name="steps_per_actor" value="$(eval int(arg('steps_per_iteration')) // int(arg('actors')))"/>
  <machine name="actors_host" address="$(arg address)" user="$(arg user)" env-loader="$(arg env_loader)"/>

  <node pkg="sa_rl" type="learner_node" name="learner" output="screen" required="true">
    <param name="auth" value="$(arg auth)"/>
    <param name="auth_key_file" value="$(arg key_checked)"/>
    <param name="algorithm" value="$(arg algo)"/>
    <param name="env" value="$(arg env)"/>
    <param name="config" value="$(arg config)"/>
    <param name="iterations" value="$(arg iterations)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="steps_per_iteration" value="$(eval int(arg('steps_per_actor')) * int(arg('actors')))"/>
    <param name="checkpoint_dir" value="$(arg out_dir)"/>
    <param name="exit_when_done" value="true"/>
  </node>
  <include file="$(find sa_rl)/launch/certifier.launch">
    <arg name="auth" value="$(arg auth)"/>
    <arg name="auth_key_file" value="$(arg key_checked)"/>
  </include>

  <node machine="actors_host" pkg="sa_rl" type="actor_node" name="actor0" output="screen">
    <param name="auth" value="$(arg auth)"/>
    <param name="auth_key_file" value="$(arg key_checked)"/>
    <param name="env" value="$(arg env)"/>
    <param name="envs" value="$(arg envs_per_actor)"/>
    <param name="steps_per_version" value="$(arg steps_per_actor)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="actor_id" value="0"/>
  </node>
  <node if="$(eval int(actors) >= 2)" machine="actors_host" pkg="sa_rl" type="actor_node" name="actor1" output="screen">
    <param name="env" value="$(arg env)"/>
    <param name="envs" value="$(arg envs_per_actor)"/>
    <param name="steps_per_version" value="$(arg steps_per_actor)"/>
    <param name="seed" value="$(eval int(arg('seed')) + 1)"/>
    <param name="actor_id" value="1"/>
  </node>
</launch>
