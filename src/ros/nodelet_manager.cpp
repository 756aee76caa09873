// The package's nodelet manager: what `nodelet manager` does (a nodelet::Loader with its load,
// unload and list services, spun until shutdown), built with the package's flags. Under
// `./sarl test --sanitize` it is instrumented like the nodelets it loads: the ASan runtime comes
// first, which Debian's uninstrumented /usr/lib/nodelet/nodelet cannot give (its loads abort
// with "ASan runtime does not come first in initial library list"). It also returns the exit
// code a nodelet asked for (sa_rl/ros/process.h), as a node's main does.
#include <nodelet/loader.h>
#include <ros/ros.h>

#include "sa_rl/ros/process.h"

int main(int argc, char** argv) {
  ros::init(argc, argv, "manager");
  nodelet::Loader loader;  // reads ~num_worker_threads as the stock manager does
  ros::spin();
  return sa_rl::ros_bridge::requested_exit_code();
}
