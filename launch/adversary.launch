<launch>
  <!-- The adversary (the perturb service) on its own, as a node or as a nodelet. -->
  <arg name="seed" default="0" doc="seed of the attacks' random stream (integer >= 0)"/>
  <arg name="nodelet_manager" default=""
       doc="name of a running nodelet manager to load the adversary into (zero-copy with the actor); empty: a node of its own"/>

  <node if="$(eval nodelet_manager == '')" pkg="sa_rl" type="adversary_node" name="adversary" output="screen">
    <rosparam file="$(find sa_rl)/config/adversary.yaml" command="load"/>
    <param name="seed" value="$(arg seed)"/>
  </node>
  <node unless="$(eval nodelet_manager == '')" pkg="nodelet" type="nodelet" name="adversary"
        args="load sa_rl/Adversary $(arg nodelet_manager)" output="screen">
    <rosparam file="$(find sa_rl)/config/adversary.yaml" command="load"/>
    <param name="seed" value="$(arg seed)"/>
  </node>
</launch>
