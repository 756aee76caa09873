#pragma once

// main() of a node executable: the same class the nodelet loads, on the process's handles.

#include <ros/ros.h>

#include "sa_rl/common/error.h"

namespace sa_rl::ros_bridge {

template <typename Node>
int node_main(int argc, char** argv, const char* name) {
  ros::init(argc, argv, name);
  try {
    Node node(ros::NodeHandle(), ros::NodeHandle("~"));
    ros::spin();
  } catch (const InputError&) {
    return 2;  // the node already reported it with ROS_FATAL
  }
  return 0;
}

}  // namespace sa_rl::ros_bridge
