// The adversary as a standalone node (see sa_rl/ros/adversary.h; the nodelet is the same class).
#include "sa_rl/ros/adversary.h"
#include "sa_rl/ros/node_main.h"

int main(int argc, char** argv) {
  return sa_rl::ros_bridge::node_main<sa_rl::ros_bridge::AdversaryNode>(argc, argv, "adversary");
}
