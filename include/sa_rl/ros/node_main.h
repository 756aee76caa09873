#pragma once

// main() of a node executable: the same class the nodelet loads, on the process's handles.

#include <ros/ros.h>

#include "sa_rl/common/error.h"
#include "sa_rl/ros/process.h"

namespace sa_rl::ros_bridge {

// Exit codes: 0 done, 2 invalid parameters (reported with ROS_FATAL before any work), 3 a
// fault stopped the run (reported; e.g. the adversary stayed unreachable), 4 an unexpected error.
template <typename Node>
int node_main(int argc, char** argv, const char* name) {
  ros::init(argc, argv, name);
  set_standalone_process();
  try {
    Node node(ros::NodeHandle(), ros::NodeHandle("~"));
    ros::spin();
  } catch (const InputError&) {
    return 2;  // the node already reported it with ROS_FATAL
  } catch (const std::exception& e) {
    ROS_FATAL("%s: %s", name, e.what());
    return 4;
  }
  return requested_exit_code();
}

}  // namespace sa_rl::ros_bridge
