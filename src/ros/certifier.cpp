#include "sa_rl/ros/certifier.h"

#include <algorithm>
#include <cmath>

#include "sa_rl/bounds/certificates.h"
#include "sa_rl/common/error.h"
#include "sa_rl/common/stats.h"

namespace sa_rl::ros_bridge {
namespace {

void summarize(CertificateResult& r) {
  if (r.per_state.empty()) return;
  r.median = median(r.per_state);
  r.max = *std::max_element(r.per_state.begin(), r.per_state.end());
  double sum = 0;
  for (double v : r.per_state) sum += v;
  r.mean = sum / static_cast<double>(r.per_state.size());
}

const char* const kKinds = "kl, action or dqn";
// The state of an LSTM step is an input to its bound as well; none is implemented.
const char* const kNoRecurrentCertificate =
    "no certificate for a recurrent_gaussian policy: a sound bound of an LSTM step over its "
    "state is not implemented (docs/known_problems.md)";

}  // namespace

CertificateResult certify_states(const PolicySnapshot& policy, const nn::Matrix& states,
                                 const std::string& kind, bounds::Method method, double eps,
                                 const bounds::AlphaCrownOptions& alpha) {
  if (is_recurrent(policy)) throw InputError(kNoRecurrentCertificate);
  const nn::Network& net = policy.policy.network;
  if (states.cols() != net.input_size()) {
    throw InputError("states have " + std::to_string(states.cols()) + " dimensions, the policy " +
                     std::to_string(net.input_size()));
  }
  const float clip = policy.policy.observation_filter
                         ? static_cast<float>(policy.policy.observation_filter->clip())
                         : 1e30f;
  // A Q policy's observations are cells in [0, 1] (MinAtar), clipped as the reference clips pixels.
  const bounds::InputBox<float> box = bounds::scaled_box(
      states, eps, policy.policy.eps_scale,
      is_q_policy(policy) ? std::make_pair(0.0f, 1.0f) : std::make_pair(-clip, clip));
  CertificateResult r;
  if (kind == "dqn") {
    if (net.output_size() < 2)
      throw InputError("kind dqn: needs a Q network with at least 2 outputs");
    const bounds::ActionCertification c =
        bounds::certify_greedy_actions(net, states, box, method, alpha);
    r.per_state.assign(c.worst_margin.data(), c.worst_margin.data() + c.worst_margin.size());
    summarize(r);
    r.mean = c.rate;
    return r;
  }
  if (kind == "action") {
    const bounds::ActionChangeBounds c =
        bounds::certify_action_change(net, states, box, method, alpha);
    r.per_state.assign(c.l2.data(), c.l2.data() + c.l2.size());
    summarize(r);
    r.action_l1 = c.l1.mean();
    r.action_l2 = c.l2.mean();
    r.action_linf = c.linf.mean();
    r.action_range = c.range.mean();
    return r;
  }
  nn::Tape<float> tape(false);
  const bounds::OutputBounds<float> b =
      bounds::compute_bounds(tape, net, box, method, nullptr, nullptr, alpha);
  if (kind == "kl") {
    if (static_cast<int>(policy.policy.log_std.size()) != net.output_size()) {
      throw InputError("kind kl: needs a Gaussian policy (log_std)");
    }
    nn::Matrix ls(1, net.output_size());
    std::copy(policy.policy.log_std.begin(), policy.policy.log_std.end(), ls.data());
    const nn::Matrix kl =
        bounds::gaussian_kl_upper_bound(b, tape.constant(net.predict(states)), tape.constant(ls))
            .value();
    r.per_state.assign(kl.data(), kl.data() + kl.size());
  } else {
    throw InputError("kind: expected " + std::string(kKinds) + ", got '" + kind + "'");
  }
  summarize(r);
  return r;
}

CertifierNode::CertifierNode(ros::NodeHandle nh, ros::NodeHandle pnh)
    : nh_(nh), pnh_(pnh), diagnostics_(nh, pnh) {
  route_core_log_to_rosconsole();
  std::string method;
  // "": each policy's own certificate (algorithms::certificate_kind of its kind).
  pnh_.param<std::string>("kind", kind_, "");
  pnh_.param<std::string>("method", method, "crown-ibp");
  pnh_.param("eps", eps_, 0.075);
  pnh_.param("num_states", num_states_, 256);
  pnh_.param("alpha_iterations", alpha_.iterations, 20);
  auto fatal = [](const std::string& what) {
    ROS_FATAL("certifier: %s", what.c_str());
    throw InputError(what);
  };
  try {
    auth_ = GraphAuth::from_params(pnh_);
  } catch (const InputError& e) {
    fatal(e.what());
  }
  if (!kind_.empty() && kind_ != "kl" && kind_ != "action" && kind_ != "dqn") {
    fatal("~kind: expected \"\" (the policy's own) or " + std::string(kKinds) + ", got '" + kind_ +
          "'");
  }
  try {
    method_ = bounds::method_from_string(method);
  } catch (const InputError& e) {
    fatal(std::string("~method: ") + e.what());
  }
  if (!(eps_ >= 0) || !std::isfinite(eps_)) fatal("~eps: expected a finite number >= 0");
  if (num_states_ < 1) fatal("~num_states: expected an integer >= 1");
  if (alpha_.iterations < 0) fatal("~alpha_iterations: expected an integer >= 0");
  ROS_INFO(
      "certifier: ~kind = %s, ~method = %s, ~eps = %g, ~num_states = %d, ~alpha_iterations = %d "
      "(alpha-crown only)",
      kind_.empty() ? "(the policy's own)" : kind_.c_str(), method.c_str(), eps_, num_states_,
      alpha_.iterations);
  policy_topic_ = nh_.resolveName("policy");
  rollouts_topic_ = nh_.resolveName("rollouts");
  certify_service_ = nh_.resolveName("certify");
  certificate_pub_ = nh_.advertise<Certificate>("certificate", 10, true);
  policy_sub_ = nh_.subscribe("policy", 1, &CertifierNode::on_policy, this);
  rollout_sub_ = nh_.subscribe("rollouts", 10, &CertifierNode::on_rollout, this);
  service_ = nh_.advertiseService("certify", &CertifierNode::certify, this);
  diagnostics_.setHardwareID("sa_rl");
  diagnostics_.add("certifier", this, &CertifierNode::diagnose);
  diagnostics_timer_ = nh_.createTimer(ros::Duration(1.0),
                                       [this](const ros::TimerEvent&) { diagnostics_.update(); });
  ROS_INFO("certifier: waiting for %s and %s", policy_sub_.getTopic().c_str(),
           rollout_sub_.getTopic().c_str());
}

void CertifierNode::on_policy(const PolicyParams::ConstPtr& msg) {
  if (!auth_.check(*msg, policy_topic_, rejections_)) return;
  try {
    PolicySnapshot s = snapshot_from_msg(*msg);
    std::lock_guard<std::mutex> lock(mutex_);
    // ATLA: a version that trains the adversary leaves the agent as it was (certified already).
    const bool agent_changed = s.atla_role != "adversary";
    policy_ = std::move(s);
    pending_ = pending_ || agent_changed;
  } catch (const std::exception& e) {
    rejections_.reject("policy", e.what());
    return;
  }
  try {
    publish_certificate();
  } catch (const std::exception& e) {
    rejections_.reject("exception.certificate", e.what());
  }
}

void CertifierNode::on_rollout(const Rollout::ConstPtr& msg) {
  if (!auth_.check(*msg, rollouts_topic_, rejections_)) return;
  try {
    take_rollout(*msg);
  } catch (const std::exception& e) {
    rejections_.reject("exception.rollout", e.what());
  }
}

void CertifierNode::take_rollout(const Rollout& msg) {
  const std::string problem = rollout_problem(msg);
  if (!problem.empty()) {
    rejections_.reject("rollout", problem);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    // ATLA's adversary iterations: the observations are the adversary's, not states of the agent.
    if (policy_ && policy_->atla_role == "adversary" && msg.policy_version == policy_->version)
      return;
    const size_t d = msg.observation_size;
    // Every kept state has the same size: a rollout of another size is refused, not mixed in.
    const int expected = policy_ ? policy_->policy.input_size()
                                 : (states_.empty() ? static_cast<int>(d)
                                                    : static_cast<int>(states_.front().size()));
    if (static_cast<int>(d) != expected) {
      rejections_.reject("rollout.size", "observation_size " + std::to_string(d) + ", expected " +
                                             std::to_string(expected));
      return;
    }
    if (!states_.empty() && states_.front().size() != d) states_.clear();
    const size_t rows = msg.policy_observations.size() / d;
    for (size_t r = 0; r < rows; ++r) {
      states_.emplace_back(msg.policy_observations.begin() + static_cast<long>(r * d),
                           msg.policy_observations.begin() + static_cast<long>((r + 1) * d));
      if (static_cast<int>(states_.size()) > num_states_) states_.pop_front();
    }
  }
  publish_certificate();
}

void CertifierNode::publish_certificate() {
  PolicySnapshot policy;
  nn::Matrix states;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!pending_ || !policy_ || states_.empty()) return;
    if (is_recurrent(*policy_)) {
      // Not a refusal: the policy is fine, there is no certificate of its kind (diagnostics).
      pending_ = false;
      ROS_INFO_ONCE("certifier: %s", kNoRecurrentCertificate);
      return;
    }
    const int d = policy_->policy.input_size();
    if (static_cast<int>(states_.front().size()) != d) {
      rejections_.reject("states", "recent states have " + std::to_string(states_.front().size()) +
                                       " dimensions, the policy " + std::to_string(d));
      states_.clear();
      return;
    }
    policy = *policy_;
    states.resize(static_cast<Eigen::Index>(states_.size()), d);
    for (size_t r = 0; r < states_.size(); ++r)
      std::copy(states_[r].begin(), states_[r].end(), states.row(r).data());
    pending_ = false;
  }
  try {
    const std::string kind = kind_.empty() ? algorithms::certificate_kind(policy.kind) : kind_;
    const CertificateResult r = certify_states(policy, states, kind, method_, eps_, alpha_);
    Certificate msg;
    msg.header.stamp = ros::Time::now();
    msg.policy_version = policy.version;
    msg.kind = kind;
    msg.method = bounds::to_string(method_);
    msg.eps = eps_;
    msg.num_states = static_cast<uint32_t>(states.rows());
    msg.mean = r.mean;
    msg.median = r.median;
    msg.max = r.max;
    msg.action_l1 = r.action_l1;
    msg.action_l2 = r.action_l2;
    msg.action_linf = r.action_linf;
    msg.action_range = r.action_range;
    auth_.sign(msg, certificate_pub_.getTopic());
    certificate_pub_.publish(msg);
    std::lock_guard<std::mutex> lock(mutex_);
    certified_version_ = policy.version;
    ++certificates_;
    last_mean_ = r.mean;
  } catch (const InputError& e) {
    rejections_.reject("policy.kind", e.what());
  }
}

bool CertifierNode::certify(Certify::Request& req, Certify::Response& res) {
  return auth_.serve(req, res, certify_service_, rejections_, [&] {
    try {
      answer(req, res);
    } catch (const std::exception& e) {
      res.ok = false;
      res.error = std::string("internal error: ") + e.what();
      rejections_.reject("exception.certify", e.what());
    }
  });
}

bool CertifierNode::answer(Certify::Request& req, Certify::Response& res) {
  auto refuse = [&](const std::string& kind, const std::string& why) {
    res.ok = false;
    res.error = why;
    rejections_.reject(kind, why);
    return true;
  };
  std::optional<PolicySnapshot> policy;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    policy = policy_;
  }
  if (!policy)
    return refuse("request.policy", "no policy received yet on " + policy_sub_.getTopic());
  bounds::Method method;
  try {
    method =
        bounds::method_from_string(req.method.empty() ? bounds::to_string(method_) : req.method);
  } catch (const InputError& e) {
    return refuse("request.method", e.what());
  }
  const std::string kind = !req.kind.empty() ? req.kind
                           : !kind_.empty()  ? kind_
                                             : algorithms::certificate_kind(policy->kind);
  if (const auto problem = certify_request_problem(req, policy->policy.input_size()))
    return refuse(problem->kind, problem->reason);
  const nn::Matrix states =
      Eigen::Map<const nn::Matrix>(req.observations.data(), req.batch, req.observation_size);
  try {
    const CertificateResult r = certify_states(*policy, states, kind, method, req.eps, alpha_);
    res.ok = true;
    res.per_state = r.per_state;
    res.certificate.header.stamp = ros::Time::now();
    res.certificate.policy_version = policy->version;
    res.certificate.kind = kind;
    res.certificate.method = bounds::to_string(method);
    res.certificate.eps = req.eps;
    res.certificate.num_states = req.batch;
    res.certificate.mean = r.mean;
    res.certificate.median = r.median;
    res.certificate.max = r.max;
    res.certificate.action_l1 = r.action_l1;
    res.certificate.action_l2 = r.action_l2;
    res.certificate.action_linf = r.action_linf;
    res.certificate.action_range = r.action_range;
  } catch (const InputError& e) {
    return refuse("request", e.what());
  }
  return true;
}

void CertifierNode::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status) {
  rejections_.report(status, "some messages or requests were rejected");
  auth_.report(status);
  std::lock_guard<std::mutex> lock(mutex_);
  status.add("certificates", certificates_);
  status.add("states_kept", states_.size());
  status.add("policy_version",
             policy_ ? std::to_string(policy_->version) : std::string("none yet"));
  status.add("certified_version",
             certified_version_ ? std::to_string(*certified_version_) : std::string("none yet"));
  status.add("last_mean", last_mean_);
  if (policy_ && is_recurrent(*policy_)) status.add("certificate", kNoRecurrentCertificate);
}

}  // namespace sa_rl::ros_bridge
