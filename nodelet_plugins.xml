<library path="lib/libsa_rl_nodelets">
  <class name="sa_rl/Adversary" type="sa_rl::ros_bridge::AdversaryNodelet" base_class_type="nodelet::Nodelet">
    <description>The adversary: the perturb service (attacks within the l-inf budget).</description>
  </class>
  <class name="sa_rl/Certifier" type="sa_rl::ros_bridge::CertifierNodelet" base_class_type="nodelet::Nodelet">
    <description>The certifier: certificates of each policy version on recent states.</description>
  </class>
</library>
