<launch>
  <!-- The adversary (the perturb service) on its own, as a node or as a nodelet. -->
  <arg name="auth" default="true" doc="sign every message and service call with the graph's key (HMAC-SHA256) and refuse what is not signed with it (docs/graph.md, Authentication); false: for debugging only, every node warns that nothing is checked"/>
  <arg name="auth_key_file" default="" doc="the graph's key: a file of 64 hex digits that only its owner may read (mode 600); empty: ROS_HOME/sa_rl/keys/HOST_PORT.key of the master, created on first use; on a graph of several hosts give every host a copy of the same file"/>
  <arg name="seed" default="0" doc="seed of the attacks' random stream (integer >= 0)"/>
  <arg name="rs_critic" default="" doc="Robust Sarsa critic file (rs_train); needed by the rs and rs_mad attacks"/>
  <arg name="adversary_policy" default="" doc="the learned adversary: its training checkpoint directory (adversary_train.launch out_dir: policy.json with its filter) or a network file (state -> one value per dimension, clipped to [-1, 1] and scaled by eps); needed by the optimal attack"/>
  <arg name="director_policy" default="" doc="PA-AD's director: its training checkpoint directory (adversary_train.launch kind:=paad out_dir) or a network file (state -> a direction in the victim's action space); needed by the paad attack"/>
  <arg name="attack_steps" default="10" doc="steps of the gradient attacks' search (critic, mad, rs, rs_mad, pgd: PGD-K)"/>
  <arg name="rs_mad_alpha" default="0.9" doc="RS+MAD: weight of the critic term"/>
  <arg name="policy_wait" default="0.5" doc="seconds an answer waits for the policy version its request names (the one the actor acts with) when it has not arrived yet; then the newest is attacked and counted"/>
  <arg name="respawn" default="true" doc="restart it 1 s after it dies (the actors and the evaluator reconnect)"/>
  <arg name="nodelet_manager" default=""
       doc="name of a running nodelet manager to load the adversary into (zero-copy with the actor); empty: a node of its own"/>

  <node if="$(eval nodelet_manager == '')" pkg="sa_rl" type="adversary_node" name="adversary" output="screen" respawn="$(arg respawn)" respawn_delay="1">
    <param name="auth" value="$(arg auth)"/>
    <param name="auth_key_file" value="$(arg auth_key_file)"/>
    <rosparam file="$(find sa_rl)/config/adversary.yaml" command="load"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="rs_critic" value="$(arg rs_critic)"/>
    <param name="adversary_policy" value="$(arg adversary_policy)"/>
    <param name="director_policy" value="$(arg director_policy)"/>
    <param name="attack_steps" value="$(arg attack_steps)"/>
    <param name="rs_mad_alpha" value="$(arg rs_mad_alpha)"/>
    <param name="policy_wait" value="$(arg policy_wait)"/>
  </node>
  <node unless="$(eval nodelet_manager == '')" pkg="nodelet" type="nodelet" name="adversary"
        args="load sa_rl/Adversary $(arg nodelet_manager)" output="screen" respawn="$(arg respawn)" respawn_delay="1">
    <param name="auth" value="$(arg auth)"/>
    <param name="auth_key_file" value="$(arg auth_key_file)"/>
    <rosparam file="$(find sa_rl)/config/adversary.yaml" command="load"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="rs_critic" value="$(arg rs_critic)"/>
    <param name="adversary_policy" value="$(arg adversary_policy)"/>
    <param name="director_policy" value="$(arg director_policy)"/>
    <param name="attack_steps" value="$(arg attack_steps)"/>
    <param name="rs_mad_alpha" value="$(arg rs_mad_alpha)"/>
    <param name="policy_wait" value="$(arg policy_wait)"/>
  </node>
</launch>
