<launch>
  <!-- Actors first .. actors-1, one actor.launch each: train.launch includes this file once and
       it includes itself for the next actor (roslaunch has no loop). Every arg of the including
       file is passed through to actor.launch. -->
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
