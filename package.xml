<?xml version="1.0"?>
<package format="3">
  <name>sa_rl</name>
  <version>0.1.0</version>
  <description>
    Robust deep reinforcement learning against adversarial perturbations on state observations
    (SA-MDP, SA-PPO, SA-DDPG, SA-DQN, attacks and certificates) as a ROS 1 actor-learner system
    over MuJoCo.
  </description>
  <maintainer email="dev@example.com">sa_rl developers</maintainer>
  <license>MIT</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <depend>roscpp</depend>
  <depend>rosbag</depend>
  <depend>std_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>diagnostic_updater</depend>
  <depend>nodelet</depend>
  <depend>pluginlib</depend>
  <exec_depend>message_runtime</exec_depend>

  <depend>eigen</depend>
  <depend>yaml-cpp</depend>
  <depend>nlohmann-json-dev</depend>
  <depend>mujoco</depend>
  <depend>zlib</depend>
  <depend>libssl-dev</depend>
  <depend>glfw3</depend>
  <depend>opengl</depend>
  <build_depend>benchmark</build_depend>
  <!-- render_episode on a headless machine: a virtual X server (it starts xvfb-run itself), and
       ffmpeg for MP4/GIF -->
  <exec_depend>xvfb</exec_depend>
  <exec_depend>ffmpeg</exec_depend>

  <test_depend>gtest</test_depend>
  <test_depend>rostest</test_depend>
  <test_depend>roslaunch</test_depend>

  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <export>
    <nodelet plugin="${prefix}/nodelet_plugins.xml"/>
    <rosbag migration_rule_file="migration_rules/messages.bmr"/>
  </export>
</package>
