<launch>
  <!-- The certifier on its own, as a node or as a nodelet. -->
  <arg name="eps" default="0.075" doc="l-inf radius in normalized observation space"/>
  <arg name="method" default="crown-ibp" doc="bound propagation: ibp, crown-ibp, crown or alpha-crown"/>
  <arg name="alpha_iterations" default="20" doc="alpha-crown: Adam steps on the relaxation (0: crown)"/>
  <arg name="kind" default="" doc="certificate: empty (each policy's own: kl for a Gaussian policy, action for a deterministic one, dqn for a Q network), or one of kl, action, dqn"/>
  <arg name="respawn" default="true" doc="restart it 1 s after it dies (the actors and the evaluator reconnect)"/>
  <arg name="nodelet_manager" default="" doc="name of a running nodelet manager to load into; empty: a node of its own"/>

  <node if="$(eval nodelet_manager == '')" pkg="sa_rl" type="certifier_node" name="certifier" output="screen" respawn="$(arg respawn)" respawn_delay="1">
    <rosparam file="$(find sa_rl)/config/certifier.yaml" command="load"/>
    <param name="eps" value="$(arg eps)"/>
    <param name="method" value="$(arg method)"/>
    <param name="alpha_iterations" value="$(arg alpha_iterations)"/>
    <param name="kind" value="$(arg kind)"/>
  </node>
  <node unless="$(eval nodelet_manager == '')" pkg="nodelet" type="nodelet" name="certifier"
        args="load sa_rl/Certifier $(arg nodelet_manager)" output="screen" respawn="$(arg respawn)" respawn_delay="1">
    <rosparam file="$(find sa_rl)/config/certifier.yaml" command="load"/>
    <param name="eps" value="$(arg eps)"/>
    <param name="method" value="$(arg method)"/>
    <param name="alpha_iterations" value="$(arg alpha_iterations)"/>
    <param name="kind" value="$(arg kind)"/>
  </node>
</launch>
