#pragma once

// Test code that plays a peer of the graph, with the graph's key as its nodes find it
// (~auth_key_file unset: the master's default key file, created by whoever comes first).

#include <gtest/gtest.h>
#include <ros/ros.h>

#include <string>

#include "sa_rl/ros/auth.h"

namespace sa_rl::test {

inline const ros_bridge::GraphAuth& graph_auth() {
  static const ros_bridge::GraphAuth auth = [] {
    ros::NodeHandle pnh("~");
    return ros_bridge::GraphAuth::from_params(pnh);
  }();
  return auth;
}

// `msg` signed for `topic` (a resolved name: a publisher's getTopic()).
template <class M>
M signed_msg(M msg, const std::string& topic) {
  graph_auth().sign(msg, topic);
  return msg;
}

// Calls with the request signed, and true only if the call went through and its answer is
// signed for this request.
template <class Service>
bool signed_call(ros::ServiceClient& client, Service& srv) {
  const std::string service = client.getService();
  graph_auth().sign_request(srv.request, service);
  const std::vector<uint8_t> sent = srv.request.auth.tag;
  if (!client.call(srv)) return false;
  std::string why;
  if (!graph_auth().check_response(srv.response, sent, service, &why)) {
    ADD_FAILURE() << why;
    return false;
  }
  return true;
}

// The same through ros::service::call(name, srv).
template <class Service>
bool signed_call(const std::string& name, Service& srv) {
  const std::string service = ros::names::resolve(name);
  graph_auth().sign_request(srv.request, service);
  const std::vector<uint8_t> sent = srv.request.auth.tag;
  if (!ros::service::call(service, srv)) return false;
  std::string why;
  if (!graph_auth().check_response(srv.response, sent, service, &why)) {
    ADD_FAILURE() << why;
    return false;
  }
  return true;
}

}  // namespace sa_rl::test
