<launch>
  <!-- Actors first .. actors-1, one actor.launch each: train.launch includes this file once and
       it includes itself for the next actor (roslaunch has no loop). Every arg of the including
       file is passed through to actor.launch. -->
  <arg name="auth" default="true" doc="sign every message and service call with the graph's key (HMAC-SHA256) and refuse what is not signed with it (docs/graph.md, Authentication); false: for debugging only, every node warns that nothing is checked"/>
  <arg name="auth_key_file" default="" doc="the graph's key: a file of 64 hex digits that only its owner may read (mode 600); empty: ROS_HOME/sa_rl/keys/HOST_PORT.key of the master, created on first use; on a graph of several hosts give every host a copy of the same file"/>
  <arg name="actors" default="1" doc="number of actors in all"/>
  <arg name="first" default="0" doc="the actor this include starts; the rest follow"/>
  <arg name="in_process" default="false" doc="actor 0 loads into the nodelet manager 'manager'; the others run as processes"/>

  <include file="$(find sa_rl)/launch/actor.launch" pass_all_args="true">
    <arg name="actor_id" value="$(arg first)"/>
    <arg name="in_process" value="$(eval in_process and int(first) == 0)"/>
  </include>
  <include if="$(eval int(first) + 1 &lt; int(actors))" file="$(find sa_rl)/launch/actors.launch" pass_all_args="true">
    <arg name="first" value="$(eval int(first) + 1)"/>
  </include>
</launch>
