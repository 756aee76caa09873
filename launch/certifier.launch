<launch>
  <!-- The certifier on its own, as a node or as a nodelet. -->
  <arg name="auth" default="true" doc="sign every message and service call with the graph's key (HMAC-SHA256) and refuse what is not signed with it (docs/graph.md, Authentication); false: for debugging only, every node warns that nothing is checked"/>
  <arg name="auth_key_file" default="" doc="the graph's key: a file of 64 hex digits that only its owner may read (mode 600); empty: ROS_HOME/sa_rl/keys/HOST_PORT.key of the master, created on first use; on a graph of several hosts give every host a copy of the same file"/>
  <arg name="eps" default="0.075" doc="l-inf radius in normalized observation space"/>
  <arg name="method" default="crown-ibp" doc="bound propagation: ibp, crown-ibp, crown or alpha-crown"/>
  <arg name="alpha_iterations" default="20" doc="alpha-crown: Adam steps on the relaxation (0: crown)"/>
  <arg name="kind" default="" doc="certificate: empty (each policy's own: kl for a Gaussian policy, action for a deterministic one, dqn for a Q network), or one of kl, action, dqn"/>
  <arg name="respawn" default="true" doc="restart it 1 s after it dies (the actors and the evaluator reconnect)"/>
  <arg name="nodelet_manager" default="" doc="name of a running nodelet manager to load into; empty: a node of its own"/>

  <node if="$(eval nodelet_manager == '')" pkg="sa_rl" type="certifier_node" name="certifier" output="screen" respawn="$(arg respawn)" respawn_delay="1">
    <param name="auth" value="$(arg auth)"/>
    <param name="auth_key_file" value="$(arg auth_key_file)"/>
    <rosparam file="$(find sa_rl)/config/certifier.yaml" command="load"/>
    <param name="eps" value="$(arg eps)"/>
    <param name="method" value="$(arg method)"/>
    <param name="alpha_iterations" value="$(arg alpha_iterations)"/>
    <param name="kind" value="$(arg kind)"/>
  </node>
  <node unless="$(eval nodelet_manager == '')" pkg="nodelet" type="nodelet" name="certifier"
        args="load sa_rl/Certifier $(arg nodelet_manager)" output="screen" respawn="$(arg respawn)" respawn_delay="1">
    <param name="auth" value="$(arg auth)"/>
    <param name="auth_key_file" value="$(arg auth_key_file)"/>
    <rosparam file="$(find sa_rl)/config/certifier.yaml" command="load"/>
    <param name="eps" value="$(arg eps)"/>
    <param name="method" value="$(arg method)"/>
    <param name="alpha_iterations" value="$(arg alpha_iterations)"/>
    <param name="kind" value="$(arg kind)"/>
  </node>
</launch>
