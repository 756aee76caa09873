#pragma once

// Process-wide facts a node class needs whether it runs as a node or as a nodelet.

#include <cstdint>
#include <stdexcept>
#include <string>

namespace sa_rl::ros_bridge {

// Nonzero, below 2^32, and different at every process start: names a process's stream of
// messages (an actor's chunks, a learner's versions) so that a restart is told apart.
uint64_t draw_process_epoch();

// node_main marks the process as owned by one node (not a nodelet manager).
void set_standalone_process();
bool standalone_process();
// Shuts ROS down (a nodelet's manager too: the run cannot go on) so that a node's main returns
// `code` (the first code asked for wins).
void request_exit(int code);
int requested_exit_code();

// The adversary did not answer (or refused): a step cannot be recorded as attacked.
class AdversaryUnavailable : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace sa_rl::ros_bridge
