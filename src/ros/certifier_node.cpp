// The certifier as a standalone node (see sa_rl/ros/certifier.h; the nodelet is the same class).
#include "sa_rl/ros/certifier.h"
#include "sa_rl/ros/node_main.h"

int main(int argc, char** argv) {
  return sa_rl::ros_bridge::node_main<sa_rl::ros_bridge::CertifierNode>(argc, argv, "certifier");
}
