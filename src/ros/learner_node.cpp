// The learner as a standalone node (see sa_rl/ros/learner.h; the nodelet is the same class).
#include "sa_rl/common/error.h"
#include "sa_rl/ros/learner.h"

int main(int argc, char** argv) {
  ros::init(argc, argv, "learner");
  try {
    sa_rl::ros_bridge::LearnerNode node(ros::NodeHandle(), ros::NodeHandle("~"));
    ros::spin();
  } catch (const sa_rl::InputError&) {
    return 2;  // already reported with ROS_FATAL
  }
  return 0;
}
