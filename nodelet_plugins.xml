<library path="lib/libsa_rl_nodelets">
  <class name="sa_rl/Adversary" type="sa_rl::ros_bridge::AdversaryNodelet" base_class_type="nodelet::Nodelet">
    <description>The adversary: the perturb service (attacks within the l-inf budget).</description>
  </class>
  <class name="sa_rl/Certifier" type="sa_rl::ros_bridge::CertifierNodelet" base_class_type="nodelet::Nodelet">
    <description>The certifier: certificates of each policy version on recent states.</description>
  </class>
  <class name="sa_rl/Actor" type="sa_rl::ros_bridge::ActorNodelet" base_class_type="nodelet::Nodelet">
    <description>The actor: steps a vectorized env with the current policy, publishes Rollout chunks.</description>
  </class>
  <class name="sa_rl/Learner" type="sa_rl::ros_bridge::LearnerNodelet" base_class_type="nodelet::Nodelet">
    <description>The learner: PPO over the actors' rollouts; publishes the policy.</description>
  </class>
</library>
