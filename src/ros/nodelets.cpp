// The node classes as nodelets, so that a launch file can put several in one process.
#include <nodelet/nodelet.h>

#include <memory>
#include <pluginlib/class_list_macros.hpp>

#include "sa_rl/ros/actor.h"
#include "sa_rl/ros/adversary.h"
#include "sa_rl/ros/certifier.h"
#include "sa_rl/ros/learner.h"

namespace sa_rl::ros_bridge {

template <typename Node>
class NodeletOf : public nodelet::Nodelet {
 private:
  void onInit() override {
    node_ = std::make_unique<Node>(getNodeHandle(), getPrivateNodeHandle());
  }
  std::unique_ptr<Node> node_;
};
using ActorNodelet = NodeletOf<ActorNode>;
using AdversaryNodelet = NodeletOf<AdversaryNode>;
using CertifierNodelet = NodeletOf<CertifierNode>;
using LearnerNodelet = NodeletOf<LearnerNode>;

}  // namespace sa_rl::ros_bridge

PLUGINLIB_EXPORT_CLASS(sa_rl::ros_bridge::ActorNodelet, nodelet::Nodelet)
PLUGINLIB_EXPORT_CLASS(sa_rl::ros_bridge::AdversaryNodelet, nodelet::Nodelet)
PLUGINLIB_EXPORT_CLASS(sa_rl::ros_bridge::CertifierNodelet, nodelet::Nodelet)
PLUGINLIB_EXPORT_CLASS(sa_rl::ros_bridge::LearnerNodelet, nodelet::Nodelet)
