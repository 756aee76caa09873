// The evaluator as a standalone node (see sa_rl/ros/evaluator.h).
#include "sa_rl/ros/evaluator.h"
#include "sa_rl/ros/node_main.h"

int main(int argc, char** argv) {
  return sa_rl::ros_bridge::node_main<sa_rl::ros_bridge::EvaluatorNode>(argc, argv, "evaluator");
}
