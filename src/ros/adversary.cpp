#include "sa_rl/ros/adversary.h"

#include <chrono>
#include <cmath>
#include <filesystem>

#include "sa_rl/attacks/attack.h"
#include "sa_rl/common/error.h"

namespace sa_rl::ros_bridge {

AdversaryNode::AdversaryNode(ros::NodeHandle nh, ros::NodeHandle pnh)
    : nh_(nh), pnh_(pnh), diagnostics_(nh, pnh), rng_(0) {
  route_core_log_to_rosconsole();
  int seed = 0, steps = 10;
  double step_size = 0, beta = 1e-5, alpha = 0.9;
  std::string rs_critic, adversary_policy, director_policy;
  pnh_.param("seed", seed, 0);
  pnh_.param("attack_steps", steps, 10);
  pnh_.param("attack_step_size", step_size, 0.0);
  pnh_.param("sgld_beta", beta, 1e-5);
  pnh_.param("rs_mad_alpha", alpha, 0.9);
  pnh_.param<std::string>("rs_critic", rs_critic, "");
  pnh_.param<std::string>("adversary_policy", adversary_policy, "");
  pnh_.param<std::string>("director_policy", director_policy, "");
  pnh_.param("policy_wait", policy_wait_, 0.5);
  auto fatal = [](const std::string& what) {
    ROS_FATAL("adversary: %s", what.c_str());
    throw InputError(what);
  };
  try {
    auth_ = GraphAuth::from_params(pnh_);
  } catch (const InputError& e) {
    fatal(e.what());
  }
  if (seed < 0) fatal("~seed: expected an integer >= 0");
  if (steps < 1) fatal("~attack_steps: expected an integer >= 1");
  if (!(step_size >= 0)) fatal("~attack_step_size: expected a number >= 0 (0: eps / steps)");
  if (!(beta >= 0)) fatal("~sgld_beta: expected a number >= 0");
  if (!(alpha >= 0 && alpha <= 1)) fatal("~rs_mad_alpha: expected a number in [0, 1]");
  if (!(policy_wait_ >= 0 && std::isfinite(policy_wait_)))
    fatal("~policy_wait: expected a number of seconds >= 0");
  options_.search.steps = steps;
  options_.search.step_size = step_size;
  options_.search.beta = beta;
  // Deterministic policies: the SA-DDPG reference's search (random start, no noise) with the
  // same step count and size.
  options_.deterministic_search.steps = steps;
  options_.deterministic_search.step_size = step_size;
  options_.pgd_steps = steps;  // PGD-10 / PGD-50: ~attack_steps
  options_.rs_mad_alpha = alpha;
  if (!rs_critic.empty()) {
    try {
      rs_critic_ = nn::feed_forward_network(nn::load_network_file(rs_critic), rs_critic);
    } catch (const InputError& e) {
      fatal(std::string("~rs_critic: ") + e.what());
    }
  }
  // A network file, or a learned adversary's training checkpoint (its policy.json, with its
  // filter).
  auto load_learned = [&](const std::string& path, const char* parameter) {
    try {
      const std::string file =
          std::filesystem::is_directory(path) ? path + "/policy.json" : path;
      nn::NetworkFile loaded = nn::load_network_file(file);
      nn::feed_forward_network(loaded, file);  // learned adversaries are MLPs
      return loaded;
    } catch (const InputError& e) {
      fatal(std::string(parameter) + ": " + e.what());
    }
    return nn::NetworkFile{};  // not reached: fatal threw
  };
  // Its output size is the victim's action size, checked at the first request (the victim
  // arrives on /policy).
  if (!director_policy.empty()) director_policy_ = load_learned(director_policy, "~director_policy");
  if (!adversary_policy.empty()) {
    adversary_policy_ = load_learned(adversary_policy, "~adversary_policy");
    const nn::Network& net = adversary_policy_->network;
    if (net.input_size() != net.output_size()) {
      fatal("~adversary_policy: " + adversary_policy + " maps " + std::to_string(net.input_size()) +
            " to " + std::to_string(net.output_size()) +
            " values; a perturbation has one per observation dimension");
    }
  }
  ROS_INFO(
      "adversary: ~seed = %d, ~attack_steps = %d, ~attack_step_size = %g (0: eps / steps), "
      "~sgld_beta = %g, ~rs_mad_alpha = %g, ~rs_critic = '%s', ~adversary_policy = '%s', "
      "~director_policy = '%s', ~policy_wait = %g s",
      seed, steps, step_size, beta, alpha, rs_critic.c_str(), adversary_policy.c_str(),
      director_policy.c_str(), policy_wait_);
  rng_ = Rng(static_cast<uint64_t>(seed));
  policy_topic_ = nh_.resolveName("policy");
  perturb_service_ = nh_.resolveName("perturb");
  ros::SubscribeOptions policy_options = ros::SubscribeOptions::create<PolicyParams>(
      "policy", 1, [this](const PolicyParams::ConstPtr& msg) { on_policy(msg); }, ros::VoidPtr(),
      &policy_queue_);
  policy_sub_ = nh_.subscribe(policy_options);
  policy_spinner_ = std::make_unique<ros::AsyncSpinner>(1, &policy_queue_);
  policy_spinner_->start();
  service_ = nh_.advertiseService("perturb", &AdversaryNode::perturb, this);
  local_service_ = std::make_unique<LocalService<Perturb>>(
      service_.getService(),
      [this](Perturb::Request& req, Perturb::Response& res) { return perturb(req, res); });
  diagnostics_.setHardwareID("sa_rl");
  diagnostics_.add("adversary", this, &AdversaryNode::diagnose);
  diagnostics_timer_ = nh_.createTimer(ros::Duration(1.0),
                                       [this](const ros::TimerEvent&) { diagnostics_.update(); });
  std::string names;
  for (const std::string& n : attacks::attack_names()) names += (names.empty() ? "" : ", ") + n;
  ROS_INFO("adversary: serving %s (attacks: %s)", service_.getService().c_str(), names.c_str());
}

void AdversaryNode::on_policy(const PolicyParams::ConstPtr& msg) {
  if (!auth_.check(*msg, policy_topic_, rejections_)) return;
  try {
    policies_.add(msg->learner_epoch, snapshot_from_msg(*msg));
  } catch (const std::exception& e) {
    rejections_.reject("policy", e.what());
  }
}

bool AdversaryNode::perturb(Perturb::Request& req, Perturb::Response& res) {
  using Clock = std::chrono::steady_clock;
  auto ns = [](Clock::duration d) {
    return static_cast<long>(std::chrono::duration_cast<std::chrono::nanoseconds>(d).count());
  };
  const Clock::time_point start = Clock::now();
  const bool served = auth_.serve(req, res, perturb_service_, rejections_, [&] {
    const Clock::time_point answer_start = Clock::now();
    try {
      answer(req, res);
    } catch (const std::exception& e) {
      res.ok = false;
      res.retry = true;  // not known to be the request's fault
      res.error = std::string("internal error: ") + e.what();
      res.observations.clear();
      rejections_.reject("exception.perturb", e.what());
    }
    answer_ns_ += ns(Clock::now() - answer_start);
  });
  handler_ns_ += ns(Clock::now() - start);
  ++handled_calls_;
  return served;
}

bool AdversaryNode::answer(Perturb::Request& req, Perturb::Response& res) {
  ++requests_;
  // retry: whether the same request may be answered later (only the wait for a policy ends).
  auto refuse = [&](const std::string& kind, const std::string& why, bool retry = false) {
    res.ok = false;
    res.retry = retry;
    res.error = why;
    rejections_.reject(kind, why);
    return true;  // the call itself succeeded: the answer carries the error
  };
  std::unique_ptr<attacks::Attack> attack;
  try {
    attack = attacks::make_attack(req.attack, options_);
  } catch (const InputError& e) {
    return refuse("request.attack", e.what());
  }
  // The request's own checks first: a malformed one is refused without waiting for a policy.
  if (const auto problem = perturb_request_problem(req, 0))
    return refuse(problem->kind, problem->reason);
  std::shared_ptr<const PolicySnapshot> policy;
  if (req.attack != "none") {
    const PolicyHistory::Lookup victim = policies_.find(
        req.learner_epoch, req.policy_version, std::chrono::duration<double>(policy_wait_));
    // Even the random attack needs the policy: its ball's per-dimension scale and clip come from
    // it, so an answer before the latched policy arrives would attack a differently sized ball.
    if (!victim.policy) {
      return refuse("request.no_policy",
                    "no policy received yet on " + policy_sub_.getTopic() +
                        ": the attack's ball and victim come from it",
                    true);
    }
    policy = victim.policy;
    if (victim.exact && !victim.newest) ++older_victims_;  // the actor has not switched yet
    if (!victim.exact) {
      ++victim_version_mismatches_;
      ROS_WARN_THROTTLE(10.0,
                        "adversary: policy version %lu (learner epoch %lu) is not here (older "
                        "than the last few received, or not received within %g s); attacking "
                        "version %lu, the newest (victim_version_mismatches: %ld)",
                        static_cast<unsigned long>(req.policy_version),
                        static_cast<unsigned long>(req.learner_epoch), policy_wait_,
                        static_cast<unsigned long>(policy->version),
                        victim_version_mismatches_.load());
    }
  } else {
    policy = policies_.newest();  // none checks the size against it, if there is one
  }
  if (policy && static_cast<int>(req.observation_size) != policy->policy.input_size()) {
    const auto problem = perturb_request_problem(req, policy->policy.input_size());
    return refuse(problem->kind, problem->reason);
  }
  const Eigen::Map<const nn::Matrix> obs(req.observations.data(), req.batch, req.observation_size);
  attacks::BudgetedPerturbation p;
  try {
    std::lock_guard<std::mutex> lock(attack_mutex_);
    attacks::Victim victim;
    if (policy && is_q_policy(*policy)) {
      // DQN: the Q network; observations are cells in [0, 1], as the reference clips pixels.
      victim.q_policy = &policy->policy.network;
      victim.eps_scale = policy->policy.eps_scale;
      victim.clip = std::make_pair(0.0f, 1.0f);
    } else if (policy && is_deterministic(*policy)) {
      // DDPG: the actor, its critic Q(s, a), the ball scaled by the state std.
      victim.actor = &policy->policy.network;
      if (policy->value && policy->value->input_size() > victim.actor->input_size())
        victim.q = &*policy->value;
      victim.action_scale = policy->policy.action_scale;
      victim.eps_scale = policy->policy.eps_scale;
    } else if (policy && is_recurrent(*policy)) {
      // A recurrent policy: its mean and value at each row's LSTM state, which the request
      // carries (the actor's before this step).
      victim.recurrent_mean = &*policy->policy.recurrent;
      victim.recurrent_value = &*policy->recurrent_value;
      const Eigen::Index h = req.victim_hidden, b = req.batch;
      auto state = [&](const std::vector<float>& hs, const std::vector<float>& cs) {
        return nn::LstmState<float>{Eigen::Map<const nn::Matrix>(hs.data(), h > 0 ? b : 0, h),
                                    Eigen::Map<const nn::Matrix>(cs.data(), h > 0 ? b : 0, h)};
      };
      victim.mean_state = state(req.victim_policy_h, req.victim_policy_c);
      victim.value_state = state(req.victim_value_h, req.victim_value_c);
      victim.log_std = policy->policy.log_std;
      if (policy->policy.observation_filter) {
        const float c = static_cast<float>(policy->policy.observation_filter->clip());
        victim.clip = std::make_pair(-c, c);
      }
    } else if (policy) {
      victim.policy_mean = &policy->policy.network;
      victim.log_std = policy->policy.log_std;
      if (policy->value) victim.value = &*policy->value;
      if (policy->policy.observation_filter) {
        const float c = static_cast<float>(policy->policy.observation_filter->clip());
        victim.clip = std::make_pair(-c, c);
      }
    }
    if (rs_critic_) victim.rs_critic = &*rs_critic_;
    if (director_policy_) {
      victim.director = &director_policy_->network;
      if (director_policy_->observation_filter)
        victim.director_filter = &*director_policy_->observation_filter;
    }
    if (adversary_policy_) {
      victim.adversary = &adversary_policy_->network;
      if (adversary_policy_->observation_filter)
        victim.adversary_filter = &*adversary_policy_->observation_filter;
    }
    Rng rng = rng_.split(req.actor_id).split(req.call);
    p = attacks::perturb_within_budget(*attack, obs, req.eps, victim, rng);
  } catch (const InputError& e) {
    return refuse("request.attack", e.what());
  }
  out_of_budget_ += p.out_of_budget;
  perturbed_rows_ += req.batch;
  res.ok = true;
  res.observations.assign(p.observations.data(), p.observations.data() + p.observations.size());
  return true;
}

void AdversaryNode::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status) {
  rejections_.report(status, "some requests or messages were rejected");
  auth_.report(status);
  status.add("requests", requests_.load());
  status.add("perturbed_rows", perturbed_rows_.load());
  status.add("out_of_budget_entries", out_of_budget_.load());
  status.add("victim_version_mismatches", victim_version_mismatches_.load());
  status.add("answers_against_an_older_version", older_victims_.load());
  const long calls = handled_calls_.load();
  // Means over every call so far; the handler's minus the answer's is the signing and checking.
  status.add("perturb_handler_mean_us", calls > 0 ? 1e-3 * handler_ns_.load() / calls : 0.0);
  status.add("perturb_answer_mean_us", calls > 0 ? 1e-3 * answer_ns_.load() / calls : 0.0);
  const std::shared_ptr<const PolicySnapshot> newest = policies_.newest();
  status.add("policy_version", newest ? std::to_string(newest->version) : std::string("none yet"));
  status.add("policy_versions_kept", policies_.size());
}

}  // namespace sa_rl::ros_bridge
