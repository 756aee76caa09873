// The actor as a standalone node (see sa_rl/ros/actor.h; the nodelet is the same class).
#include "sa_rl/common/error.h"
#include "sa_rl/ros/actor.h"

int main(int argc, char** argv) {
  ros::init(argc, argv, "actor");
  try {
    sa_rl::ros_bridge::ActorNode node(ros::NodeHandle(), ros::NodeHandle("~"));
    ros::spin();
  } catch (const sa_rl::InputError&) {
    return 2;  // already reported with ROS_FATAL
  }
  return 0;
}
