#include "sa_rl/ros/adversary.h"

#include <cmath>

#include "sa_rl/attacks/attack.h"
#include "sa_rl/common/error.h"

namespace sa_rl::ros_bridge {

AdversaryNode::AdversaryNode(ros::NodeHandle nh, ros::NodeHandle pnh)
    : nh_(nh), pnh_(pnh), diagnostics_(nh, pnh), rng_(0) {
  route_core_log_to_rosconsole();
  int seed = 0;
  pnh_.param("seed", seed, 0);
  if (seed < 0) {
    ROS_FATAL("adversary: ~seed: expected an integer >= 0, got %d", seed);
    throw InputError("~seed: expected an integer >= 0");
  }
  ROS_INFO("adversary: ~seed = %d", seed);
  rng_ = Rng(static_cast<uint64_t>(seed));
  policy_sub_ = nh_.subscribe("policy", 1, &AdversaryNode::on_policy, this);
  service_ = nh_.advertiseService("perturb", &AdversaryNode::perturb, this);
  diagnostics_.setHardwareID("sa_rl");
  diagnostics_.add("adversary", this, &AdversaryNode::diagnose);
  diagnostics_timer_ = nh_.createTimer(ros::Duration(1.0),
                                       [this](const ros::TimerEvent&) { diagnostics_.update(); });
  ROS_INFO("adversary: serving %s (attacks: none, random)", service_.getService().c_str());
}

void AdversaryNode::on_policy(const PolicyParams::ConstPtr& msg) {
  try {
    PolicySnapshot s = snapshot_from_msg(*msg);
    std::lock_guard<std::mutex> lock(mutex_);
    policy_ = std::move(s);
  } catch (const InputError& e) {
    rejections_.reject("policy", e.what());
  }
}

bool AdversaryNode::perturb(Perturb::Request& req, Perturb::Response& res) {
  ++requests_;
  auto refuse = [&](const std::string& kind, const std::string& why) {
    res.ok = false;
    res.error = why;
    rejections_.reject(kind, why);
    return true;  // the call itself succeeded: the answer carries the error
  };
  std::unique_ptr<attacks::Attack> attack;
  try {
    attack = attacks::make_attack(req.attack);
  } catch (const InputError& e) {
    return refuse("request.attack", e.what());
  }
  if (!(req.eps >= 0) || !std::isfinite(req.eps)) {
    return refuse("request.eps",
                  "eps: expected a finite number >= 0, got " + std::to_string(req.eps));
  }
  if (req.batch == 0 || req.observation_size == 0 ||
      req.observations.size() != static_cast<size_t>(req.batch) * req.observation_size) {
    return refuse("request.size", "observations: " + std::to_string(req.observations.size()) +
                                      " values for batch " + std::to_string(req.batch) +
                                      " x observation_size " +
                                      std::to_string(req.observation_size));
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (policy_ && static_cast<int>(req.observation_size) != policy_->policy.network.input_size()) {
      return refuse("request.dimension", "observation_size " +
                                             std::to_string(req.observation_size) +
                                             " does not match the policy's input size " +
                                             std::to_string(policy_->policy.network.input_size()));
    }
  }
  for (float v : req.observations) {
    if (!std::isfinite(v)) return refuse("request.values", "observations: non-finite value");
  }
  const Eigen::Map<const nn::Matrix> obs(req.observations.data(), req.batch, req.observation_size);
  attacks::BudgetedPerturbation p;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    p = attacks::perturb_within_budget(*attack, obs, req.eps, rng_);
  }
  out_of_budget_ += p.out_of_budget;
  perturbed_rows_ += req.batch;
  res.ok = true;
  res.observations.assign(p.observations.data(), p.observations.data() + p.observations.size());
  return true;
}

void AdversaryNode::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status) {
  rejections_.report(status, "some requests or messages were rejected");
  status.add("requests", requests_.load());
  status.add("perturbed_rows", perturbed_rows_.load());
  status.add("out_of_budget_entries", out_of_budget_.load());
  std::lock_guard<std::mutex> lock(mutex_);
  status.add("policy_version",
             policy_ ? std::to_string(policy_->version) : std::string("none yet"));
}

}  // namespace sa_rl::ros_bridge
