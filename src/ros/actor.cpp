#include "sa_rl/ros/actor.h"

#include <boost/make_shared.hpp>
#include <cmath>
#include <functional>
#include <optional>

#include "sa_rl/EpisodeStats.h"
#include "sa_rl/Perturb.h"
#include "sa_rl/Rollout.h"
#include "sa_rl/algorithms/adversary_mdp.h"
#include "sa_rl/algorithms/atla.h"
#include "sa_rl/attacks/attack.h"
#include "sa_rl/common/error.h"
#include "sa_rl/ros/local_service.h"

namespace sa_rl::ros_bridge {

ActorNode::ActorNode(ros::NodeHandle nh, ros::NodeHandle pnh)
    : nh_(nh), pnh_(pnh), diagnostics_(nh, pnh) {
  route_core_log_to_rosconsole();
  pnh_.param<std::string>("env", env_name_, "InvertedPendulum-v2");
  pnh_.param("envs", envs_, 4);
  pnh_.param("threads", threads_, 1);
  pnh_.param("seed", seed_, 0);
  pnh_.param("actor_id", actor_id_, 0);
  pnh_.param("steps_per_version", steps_per_version_, 2048);
  pnh_.param("chunk_steps", chunk_steps_, 64);
  pnh_.param<std::string>("mode", mode_, "on_policy");
  pnh_.param<std::string>("attack", attack_, "none");
  pnh_.param("eps", eps_, 0.0);
  pnh_.param("attack_ratio", attack_ratio_, 1.0);
  pnh_.param<std::string>("learner", learner_name_, "learner");
  epoch_ = draw_process_epoch();
  pnh_.param("deterministic", deterministic_, false);
  pnh_.param("update_filter", update_filter_, true);
  pnh_.param("record_simulator_states", record_simulator_states_, false);
  pnh_.param("perturb_timeout", perturb_timeout_, 2.0);
  pnh_.param("perturb_retries", perturb_retries_, 3);
  pnh_.param("service_timeout", service_timeout_, 30.0);
  pnh_.param("local_perturb", local_perturb_, true);
  algorithms::AdversaryTask victim;
  pnh_.param<std::string>("victim", victim.victim, "");
  pnh_.param("victim_eps", victim.eps, 0.0);
  pnh_.param("victim_deterministic", victim.deterministic_victim, true);
  std::string victim_kind;
  pnh_.param<std::string>("victim_kind", victim_kind, "sa_rl");
  learner_name_ = ros::names::resolve(nh_.getNamespace(), learner_name_);
  auto fatal = [](const std::string& what) {
    ROS_FATAL("actor: %s", what.c_str());
    throw InputError(what);
  };
  try {
    auth_ = GraphAuth::from_params(pnh_);
  } catch (const InputError& e) {
    fatal(e.what());
  }
  if (envs_ < 1) fatal("~envs: expected an integer >= 1");
  if (threads_ < 1) fatal("~threads: expected an integer >= 1");
  if (seed_ < 0 || actor_id_ < 0) fatal("~seed and ~actor_id: expected integers >= 0");
  if (chunk_steps_ < 1) fatal("~chunk_steps: expected an integer >= 1");
  if (steps_per_version_ < envs_ || steps_per_version_ % envs_ != 0) {
    fatal("~steps_per_version: expected a positive multiple of ~envs (" + std::to_string(envs_) +
          ")");
  }
  if (mode_ != "on_policy" && mode_ != "streaming" && mode_ != "off_policy")
    fatal("~mode: expected on_policy, streaming or off_policy, got '" + mode_ + "'");
  if (!(eps_ >= 0)) fatal("~eps: expected a number >= 0");
  try {
    attacks::check_attack_name(attack_, "~attack");
    victim.kind = algorithms::parse_adversary_kind(victim_kind, "~victim_kind");
  } catch (const InputError& e) {
    fatal(e.what());
  }
  if (!(attack_ratio_ > 0 && attack_ratio_ <= 1))
    fatal("~attack_ratio: expected a number in (0, 1] (the fraction of steps attacked)");
  if (attack_ratio_ < 1 && mode_ != "on_policy")
    fatal("~attack_ratio: below 1 only for on_policy actors (training baselines; mode is " + mode_ +
          ")");
  if (!(perturb_timeout_ > 0)) fatal("~perturb_timeout: expected a number of seconds > 0");
  if (perturb_retries_ < 0) fatal("~perturb_retries: expected an integer >= 0");
  if (!(service_timeout_ > 0)) fatal("~service_timeout: expected a number of seconds > 0");
  if (!victim.victim.empty() && (mode_ != "on_policy" || attack_ != "none"))
    fatal("~victim: adversary training steps on_policy and unattacked (mode " + mode_ +
          ", attack " + attack_ + ")");
  try {
    // With ~victim, the task is the victim's adversary MDP (the actor's policy is the adversary).
    env_ = std::make_unique<envs::VectorEnv>(algorithms::task_factory(env_name_, victim), envs_,
                                             static_cast<uint64_t>(seed_), threads_);
  } catch (const InputError& e) {
    fatal(std::string(victim.victim.empty() ? "~env: " : "~victim: ") + e.what());
  }
  trains_adversary_of_victim_ = !victim.victim.empty();
  atla_rng_ = Rng(static_cast<uint64_t>(seed_) * 7919 + static_cast<uint64_t>(actor_id_))
                  .split(0x61746c61);  // "atla"
  if (!victim.victim.empty()) {
    ROS_INFO(
        "actor %d: training the adversary of ~victim = %s, ~victim_eps = %g, "
        "~victim_deterministic = %s",
        actor_id_, victim.victim.c_str(), victim.eps,
        victim.deterministic_victim ? "true" : "false");
  }
  ROS_INFO(
      "actor %d: ~env = %s, ~envs = %d, ~steps_per_version = %d, ~chunk_steps = %d, ~mode = %s, "
      "~attack = %s, ~attack_ratio = %g, "
      "~eps = %g, ~seed = %d, ~deterministic = %s, ~update_filter = %s, ~perturb_timeout = %g s, "
      "~perturb_retries = %d, ~service_timeout = %g s, ~record_simulator_states = %s, "
      "~local_perturb = %s; epoch %lu",
      actor_id_, env_name_.c_str(), envs_, steps_per_version_, chunk_steps_, mode_.c_str(),
      attack_.c_str(), attack_ratio_, eps_, seed_, deterministic_ ? "true" : "false",
      update_filter_ ? "true" : "false", perturb_timeout_, perturb_retries_, service_timeout_,
      record_simulator_states_ ? "true" : "false", local_perturb_ ? "true" : "false",
      static_cast<unsigned long>(epoch_));
  filter_ = nn::ObservationFilter(env_->observation_size(), 10.0);
  filter_.set_frozen(!update_filter_);
  collector_ = std::make_unique<algorithms::RolloutCollector>(*env_, filter_, 10.0);
  collector_->set_deterministic(deterministic_);
  collector_->set_record_simulator_states(record_simulator_states_);
  collector_->set_perturb_ratio(
      attack_ratio_, static_cast<uint64_t>(seed_) * 104729 + static_cast<uint64_t>(actor_id_) + 1);
  deterministic_collector_ = std::make_unique<algorithms::DeterministicCollector>(*env_);
  deterministic_collector_->set_record_simulator_states(record_simulator_states_);
  // Messages published before a subscriber is connected are lost, and an on-policy iteration
  // would then never complete: note who is connected and publish only once the learner is.
  ros::AdvertiseOptions options = ros::AdvertiseOptions::create<Rollout>(
      "rollouts", 100,
      [this](const ros::SingleSubscriberPublisher& p) {
        on_subscriber(p.getSubscriberName(), true);
      },
      [this](const ros::SingleSubscriberPublisher& p) {
        on_subscriber(p.getSubscriberName(), false);
      },
      ros::VoidConstPtr(), nullptr);
  rollout_pub_ = nh_.advertise(options);
  episode_pub_ = nh_.advertise<EpisodeStats>("episodes", 100);
  status_pub_ = nh_.advertise<ActorStatus>("actor_status", 10);
  if (attack_ != "none") {
    perturb_client_ = std::make_unique<DeadlineClient<Perturb>>(nh_, "perturb", true);
    perturb_service_ = nh_.resolveName("perturb");
  }
  // Resolved before subscribing: a callback may run before subscribe() returns.
  policy_topic_ = nh_.resolveName("policy");
  credits_topic_ = nh_.resolveName("step_credits");
  policy_sub_ = nh_.subscribe("policy", 1, &ActorNode::on_policy, this);
  if (mode_ == "off_policy")
    credits_sub_ = nh_.subscribe("step_credits", 10, &ActorNode::on_credits, this);
  status_timer_ = nh_.createWallTimer(ros::WallDuration(0.5),
                                      [this](const ros::WallTimerEvent&) { publish_status(); });
  diagnostics_.setHardwareID("sa_rl");
  diagnostics_.add("actor " + std::to_string(actor_id_), this, &ActorNode::diagnose);
  diagnostics_timer_ = nh_.createTimer(ros::Duration(1.0),
                                       [this](const ros::TimerEvent&) { diagnostics_.update(); });
  worker_ = std::thread([this] { run(); });
}

ActorNode::~ActorNode() {
  stop_ = true;
  policy_changed_.notify_all();
  if (worker_.joinable()) worker_.join();
}

void ActorNode::on_subscriber(const std::string& name, bool connected) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (name == learner_name_) learner_connected_ = connected;
  }
  policy_changed_.notify_all();
}

void ActorNode::on_policy(const PolicyParams::ConstPtr& msg) {
  if (!auth_.check(*msg, policy_topic_, rejections_)) return;
  try {
    PolicySnapshot s = snapshot_from_msg(*msg);
    // Discrete tasks: the policy is a Q network with one output per action.
    const int outputs = env_->num_actions() > 0 ? env_->num_actions() : env_->action_size();
    const bool fits = s.policy.input_size() == env_->observation_size() &&
                      s.policy.output_size() == outputs;
    if (is_deterministic(s)) {
      if (!fits || mode_ == "on_policy") {
        throw InputError("a deterministic policy for " + env_name_ + " (" +
                         std::to_string(env_->observation_size()) + " observations, " +
                         std::to_string(outputs) +
                         " actions) acts in off_policy or streaming mode");
      }
    } else if (!fits || static_cast<int>(s.policy.log_std.size()) != env_->action_size() ||
               !(s.value || s.recurrent_value) || mode_ == "off_policy") {
      throw InputError("a Gaussian policy and a value network for " + env_name_ + " (" +
                       std::to_string(env_->observation_size()) + " observations, " +
                       std::to_string(env_->action_size()) +
                       " actions) acting on_policy or streaming were expected");
    }
    if (is_recurrent(s) && trains_adversary_of_victim_)
      throw InputError("a recurrent policy does not act on a victim's adversary MDP (~victim)");
    if (!s.atla_role.empty() && (mode_ != "on_policy" || attack_ != "none" ||
                                 trains_adversary_of_victim_ || env_->num_actions() > 0)) {
      throw InputError("an ATLA policy (" + s.atla_role +
                       " iteration) acts on_policy, unattacked, on a continuous task (mode " +
                       mode_ + ", attack " + attack_ +
                       (trains_adversary_of_victim_ ? ", ~victim set" : "") + ")");
    }
    std::map<uint32_t, long> mine;
    for (const algorithms::Grant& g : grants_from_msg(*msg)) {
      if (g.stream.actor != static_cast<uint32_t>(actor_id_) || g.stream.epoch != epoch_) continue;
      if (g.steps % envs_ != 0) {
        throw InputError("grant " + std::to_string(g.id) + " of " + std::to_string(g.steps) +
                         " steps is not a multiple of ~envs (" + std::to_string(envs_) + ")");
      }
      mine[g.id] = g.steps;
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      latest_ = std::move(s);
      latest_learner_epoch_ = msg->learner_epoch;
      latest_grants_ = std::move(mine);
    }
    policy_changed_.notify_all();
  } catch (const std::exception& e) {
    rejections_.reject("policy", e.what());
  }
}

void ActorNode::on_credits(const StepCredits::ConstPtr& msg) {
  if (!auth_.check(*msg, credits_topic_, rejections_)) return;
  try {
    const size_t n = msg->actor_ids.size();
    if (msg->actor_epochs.size() != n || msg->allowed_steps.size() != n || n > kMaxGrants) {
      throw InputError("step_credits: " + std::to_string(n) + " actor ids, " +
                       std::to_string(msg->actor_epochs.size()) + " epochs, " +
                       std::to_string(msg->allowed_steps.size()) + " step counts");
    }
    for (size_t k = 0; k < n; ++k) {
      if (msg->actor_ids[k] != static_cast<uint32_t>(actor_id_) || msg->actor_epochs[k] != epoch_)
        continue;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        credit_ = std::make_pair(msg->learner_epoch, static_cast<long>(msg->allowed_steps[k]));
      }
      policy_changed_.notify_all();
    }
  } catch (const std::exception& e) {
    rejections_.reject("step_credits", e.what());
  }
}

nn::Matrix ActorNode::perturb(const nn::Matrix& observations) {
  Perturb srv;
  const size_t values = static_cast<size_t>(observations.size());
  std::string why;
  // At least ~perturb_retries retries, and for ~service_timeout after the first failure: an
  // adversary that restarts is back after its respawn delay, and refuses until it has the policy.
  std::optional<std::chrono::steady_clock::time_point> first_failure;
  const uint64_t call = calls_made_++;  // the same number on every retry: the same draws
  int attempt = 0;
  for (;; ++attempt) {
    if (stop_ || !ros::ok()) break;
    if (attempt > 0) {
      if (!first_failure) first_failure = std::chrono::steady_clock::now();
      const double failing =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - *first_failure).count();
      if (attempt > perturb_retries_ && failing > service_timeout_) break;
      ++perturb_retries_done_;
      ROS_WARN("actor %d: perturb failed (%s); retry %d with a new client (%.1f of %g s)",
               actor_id_, why.c_str(), attempt, failing, service_timeout_);
      ros::WallDuration(0.25).sleep();
      if (!perturb_client_->wait_for_service(std::max(0.1, service_timeout_ - failing))) {
        why = "the perturb service did not come back within " + std::to_string(service_timeout_) +
              " s (" + why + ")";
        continue;
      }
    }
    // The whole request each time: a call abandoned at its deadline keeps the one it was given.
    srv.request.learner_epoch = acting_learner_epoch_;
    srv.request.policy_version = acting_version_;
    srv.request.attack = attack_;
    srv.request.eps = eps_;
    srv.request.batch = static_cast<uint32_t>(observations.rows());
    srv.request.observation_size = static_cast<uint32_t>(observations.cols());
    srv.request.observations.assign(observations.data(), observations.data() + values);
    srv.request.actor_id = static_cast<uint32_t>(actor_id_);
    srv.request.call = call;
    if (acting_recurrent_) {
      // The states the step about to be taken starts from (the collector's, before it acts).
      const nn::LstmState<float>& p = collector_->policy_state();
      const nn::LstmState<float>& v = collector_->value_state();
      srv.request.victim_hidden = static_cast<uint32_t>(p.h.cols());
      srv.request.victim_policy_h.assign(p.h.data(), p.h.data() + p.h.size());
      srv.request.victim_policy_c.assign(p.c.data(), p.c.data() + p.c.size());
      srv.request.victim_value_h.assign(v.h.data(), v.h.data() + v.h.size());
      srv.request.victim_value_c.assign(v.c.data(), v.c.data() + v.c.size());
    }
    srv.response = Perturb::Response();
    auth_.sign_request(srv.request, perturb_service_);
    const std::vector<uint8_t> sent = srv.request.auth.tag;  // what the answer is signed for
    const auto start = std::chrono::steady_clock::now();
    std::optional<bool> local;
    if (local_perturb_) local = LocalService<Perturb>::call(perturb_service_, srv);
    if (local) {
      ++perturb_local_calls_;
      if (!*local) why = "the adversary in this process failed the call";
    }
    const bool called = local ? *local : perturb_client_->call(srv, perturb_timeout_, &why);
    perturb_nanoseconds_ += std::chrono::duration_cast<std::chrono::nanoseconds>(
                                std::chrono::steady_clock::now() - start)
                                .count();
    ++perturb_calls_;
    if (called && !local) {
      perturb_service_nanoseconds_ += perturb_client_->last_call_time().count();
      ++perturb_service_calls_;
    }
    if (!called) {
      ++perturb_failures_;
      rejections_.reject("perturb.call", why);
      continue;
    }
    if (!auth_.check_response(srv.response, sent, perturb_service_, &why)) {
      ++perturb_failures_;
      rejections_.reject("auth.perturb.response", why);
      continue;
    }
    if (!srv.response.ok) {
      // A restarted adversary refuses until it has the policy (retry); a request it will refuse
      // every time (an unknown attack, one the victim cannot take) fails the steps at once.
      ++perturb_failures_;
      why = "the adversary refused: " + srv.response.error;
      rejections_.reject("perturb.refused", srv.response.error);
      if (!srv.response.retry) {
        ++attempt;
        why += " (it will refuse it again)";
        break;
      }
      continue;
    }
    if (srv.response.observations.size() != values) {
      ++perturb_failures_;
      why = "the adversary answered with " + std::to_string(srv.response.observations.size()) +
            " values for " + std::to_string(values);
      rejections_.reject("perturb.response", why);
      continue;
    }
    bool finite = true;
    for (float v : srv.response.observations) finite = finite && std::isfinite(v);
    if (!finite) {
      ++perturb_failures_;
      why = "the adversary answered with non-finite observations";
      rejections_.reject("perturb.response", why);
      continue;
    }
    return Eigen::Map<const nn::Matrix>(srv.response.observations.data(), observations.rows(),
                                        observations.cols());
  }
  throw AdversaryUnavailable("no perturbation after " + std::to_string(attempt) +
                             " attempts: " + why);
}

void ActorNode::publish_status() {
  try {
    ActorStatus s;
    s.header.stamp = ros::Time::now();
    s.actor_id = static_cast<uint32_t>(actor_id_);
    s.actor_epoch = epoch_;
    s.envs = static_cast<uint32_t>(envs_);
    s.chunk_steps = static_cast<uint32_t>(chunk_steps_);
    s.learner_epoch = acting_learner_epoch_;
    s.policy_version = acting_version_;
    s.env_steps = static_cast<uint64_t>(steps_.load());
    {
      std::lock_guard<std::mutex> lock(mutex_);
      s.state = state_;
      s.error = error_;
    }
    auth_.sign(s, status_pub_.getTopic());
    status_pub_.publish(s);
  } catch (const std::exception& e) {
    rejections_.reject("exception.status", e.what());
  }
}

void ActorNode::fail(const std::string& why) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    state_ = "failed";
    error_ = why;
  }
  ROS_FATAL("actor %d: %s; no more steps are published", actor_id_, why.c_str());
  // Tell the learner or evaluator before going: they stop the run with this reason.
  for (int i = 0; i < 3; ++i) {
    publish_status();
    ros::WallDuration(0.2).sleep();
  }
  request_exit(3);
}

void ActorNode::publish_chunk(const algorithms::StepChunk& chunk, const PolicySnapshot& policy) {
  ChunkOrigin origin;
  origin.actor_id = static_cast<uint32_t>(actor_id_);
  origin.actor_epoch = epoch_;
  origin.sequence = sequence_++;
  origin.learner_epoch = acting_learner_epoch_;
  origin.policy_version = policy.version;
  // Published as a shared pointer: subscribers in the same process get it without a copy.
  const Rollout::Ptr out = boost::make_shared<Rollout>(to_msg(chunk, origin));
  out->header.stamp = ros::Time::now();
  auth_.sign(*out, rollout_pub_.getTopic());
  rollout_pub_.publish(out);
  if (!chunk.finished.empty()) {
    EpisodeStats e;
    e.header.stamp = out->header.stamp;
    e.actor_id = static_cast<uint32_t>(actor_id_);
    e.policy_version = policy.version;
    e.returns.assign(out->episode_returns.begin(), out->episode_returns.end());
    e.lengths = out->episode_lengths;
    auth_.sign(e, episode_pub_.getTopic());
    episode_pub_.publish(e);
    episodes_ += static_cast<long>(chunk.finished.size());
  }
  steps_ += static_cast<long>(chunk.steps) * chunk.envs;
  ++chunks_;
}

void ActorNode::run() {
  try {
    act();
  } catch (const AdversaryUnavailable& e) {
    fail(e.what());
  } catch (const std::exception& e) {
    fail(std::string("unexpected error: ") + e.what());
  }
}

void ActorNode::act() {
  if (attack_ != "none") {
    ROS_INFO("actor %d: waiting up to %g s for the perturb service", actor_id_, service_timeout_);
    if (!perturb_client_->wait_for_service(service_timeout_)) {
      throw AdversaryUnavailable("the perturb service did not come up within " +
                                 std::to_string(service_timeout_) + " s (~service_timeout)");
    }
  }
  ROS_INFO("actor %d: waiting for a policy on %s and for %s to subscribe to %s", actor_id_,
           policy_sub_.getTopic().c_str(), learner_name_.c_str(), rollout_pub_.getTopic().c_str());
  // What this process collected: per (learner epoch, version), the steps of each grant.
  uint64_t collected_epoch = 0, collected_version = 0;
  std::map<uint32_t, long> collected;
  std::optional<std::pair<uint64_t, uint64_t>> streamed;  // streaming: (learner epoch, version)
  Rng rng(static_cast<uint64_t>(seed_) * 7919 + static_cast<uint64_t>(actor_id_));
  const algorithms::Perturbation hook = [this](const nn::Matrix& obs) { return perturb(obs); };
  const bool on_policy = mode_ == "on_policy", off_policy = mode_ == "off_policy";
  const long chunk_size = static_cast<long>(chunk_steps_) * envs_;
  // Off-policy: the learner's credit for this process allows one more chunk.
  auto credited = [&] {
    return credit_ && latest_ && credit_->first == latest_learner_epoch_ &&
           steps_.load() + chunk_size <= credit_->second;
  };
  // The grant this process still owes steps for in the latest policy (id, steps left), if any.
  auto owed = [&]() -> std::optional<std::pair<uint32_t, long>> {
    if (!latest_) return std::nullopt;
    const bool same =
        latest_learner_epoch_ == collected_epoch && latest_->version == collected_version;
    for (const auto& [id, steps] : latest_grants_) {
      const long done = same && collected.count(id) ? collected.at(id) : 0;
      if (done < steps) return std::make_pair(id, steps - done);
    }
    return std::nullopt;
  };
  while (!stop_ && ros::ok()) {
    PolicySnapshot policy;
    uint64_t learner_epoch = 0;
    std::pair<uint32_t, long> grant{0, 0};
    {
      std::unique_lock<std::mutex> lock(mutex_);
      state_ = "waiting";
      // Chunks published before the learner's subscription is connected are lost.
      auto ready = [&] {
        if (!learner_connected_ || !latest_) return false;
        if (on_policy) return owed().has_value();
        if (off_policy) return credited();
        return true;
      };
      policy_changed_.wait_for(lock, std::chrono::milliseconds(200),
                               [&] { return stop_ || ready(); });
      if (stop_ || !ready()) continue;
      policy = *latest_;
      learner_epoch = latest_learner_epoch_;
      if (on_policy) {
        grant = *owed();
        if (learner_epoch != collected_epoch || policy.version != collected_version) {
          collected.clear();
          collected_epoch = learner_epoch;
          collected_version = policy.version;
        }
      }
      state_ = "collecting";
    }
    const bool new_policy =
        !streamed || streamed->first != learner_epoch || streamed->second != policy.version;
    acting_version_ = policy.version;
    acting_learner_epoch_ = learner_epoch;
    acting_recurrent_ = is_recurrent(policy);
    // ATLA: in the adversary's iterations the adversary acts on the agent's adversary MDP.
    const bool atla_adversary = policy.atla_role == "adversary";
    if (atla_adversary) prepare_atla_adversary(policy);
    algorithms::RolloutCollector& collector = atla_adversary ? *atla_collector_ : *collector_;
    nn::ObservationFilter& filter = atla_adversary ? atla_filter_ : filter_;
    const nn::NetworkFile& acting = atla_adversary ? *policy.atla_adversary : policy.policy;
    // The policy's filter is the learner's: start from it, keep updating it while acting.
    if (new_policy && acting.observation_filter && acting.observation_filter->stats().count() > 0) {
      filter.stats().restore(acting.observation_filter->stats().count(),
                             acting.observation_filter->stats().mean(),
                             acting.observation_filter->stats().m2());
      collector.renormalize();
    }
    streamed = std::make_pair(learner_epoch, policy.version);
    if (is_deterministic(policy)) {
      act_deterministic(policy, rng, attack_ != "none" ? &hook : nullptr);
      continue;
    }
    // ATLA's agent iterations: every observation perturbed by a sample of the adversary.
    std::optional<algorithms::GaussianPolicy> adversary;
    std::optional<algorithms::RecurrentGaussianPolicy> recurrent_adversary;
    algorithms::Perturbation atla_hook;
    if (policy.atla_role == "agent" && is_recurrent(policy)) {
      // LSTM policies: the adversary carries its own state through this version's chunks.
      recurrent_adversary.emplace(algorithms::RecurrentGaussianPolicy{
          *policy.atla_adversary->recurrent, policy.atla_adversary->log_std});
      atla_hook = algorithms::sampled_recurrent_adversary_perturbation(
          *recurrent_adversary, &*policy.atla_adversary->observation_filter, policy.atla_eps,
          static_cast<float>(policy.policy.observation_filter->clip()), atla_rng_);
    } else if (policy.atla_role == "agent") {
      adversary.emplace(algorithms::GaussianPolicy{policy.atla_adversary->network,
                                                   policy.atla_adversary->log_std});
      const float clip = static_cast<float>(policy.policy.observation_filter->clip());
      atla_hook =
          policy.atla_adversary_kind == algorithms::AdversaryKind::kPolicy
              ? algorithms::sampled_director_perturbation(
                    *adversary, &*policy.atla_adversary->observation_filter,
                    policy.policy.network, policy.atla_eps, clip, atla_rng_)
              : algorithms::sampled_adversary_perturbation(
                    *adversary, &*policy.atla_adversary->observation_filter, policy.atla_eps,
                    clip, atla_rng_);
    }
    const algorithms::Perturbation* perturbation =
        attack_ != "none" ? &hook : (atla_hook ? &atla_hook : nullptr);
    // A recurrent policy: the collector carries each copy's LSTM states across chunks.
    std::function<algorithms::StepChunk(int)> collect;
    if (is_recurrent(policy)) {
      const nn::RecurrentNetwork* value =
          atla_adversary ? &*policy.atla_adversary_recurrent_value : &*policy.recurrent_value;
      collect = [&, value,
                 acting_policy = algorithms::RecurrentGaussianPolicy{*acting.recurrent,
                                                                     acting.log_std}](int n) {
        return collector.collect_steps(acting_policy, *value, n, rng, perturbation);
      };
    } else {
      const nn::Network* value = atla_adversary ? &*policy.atla_adversary_value : &*policy.value;
      collect = [&, value, acting_policy = algorithms::GaussianPolicy{acting.network,
                                                                      acting.log_std}](int n) {
        return collector.collect_steps(acting_policy, *value, n, rng, perturbation);
      };
    }
    int left = on_policy ? static_cast<int>(grant.second / envs_) : steps_per_version_ / envs_;
    while (left > 0 && !stop_ && ros::ok()) {
      const int n = std::min(left, chunk_steps_);
      const algorithms::StepChunk chunk = collect(n);
      publish_chunk(chunk, policy);
      left -= n;
      std::lock_guard<std::mutex> lock(mutex_);
      if (on_policy) {
        collected[grant.first] += static_cast<long>(n) * envs_;
        // The learner may have shrunk the grant (it gave up on us) or moved on.
        const auto o = owed();
        if (!o || o->first != grant.first) break;
        left = std::min<long>(left, o->second / envs_);
      } else if (latest_ &&
                 (latest_->version != policy.version || latest_learner_epoch_ != learner_epoch)) {
        break;  // act with the newer policy
      }
    }
  }
}

void ActorNode::prepare_atla_adversary(const PolicySnapshot& policy) {
  const std::pair<uint64_t, uint64_t> holds{acting_learner_epoch_.load(), policy.version};
  if (atla_victim_ == holds) return;
  // The agent as a victim: its policy with its (frozen) filter, sampling as it does in training.
  auto victim = std::make_shared<PolicySnapshot>();
  victim->version = policy.version;
  victim->kind = policy.kind;  // an LSTM agent is a recurrent victim
  victim->algorithm = is_recurrent(policy) ? "ppo_lstm" : "ppo";
  victim->policy = policy.policy;
  if (!atla_env_) {
    atla_env_ = std::make_unique<envs::VectorEnv>(
        algorithms::adversary_factory(env_name_, victim, policy.atla_eps, false,
                                      policy.atla_adversary_kind),
        envs_,
        static_cast<uint64_t>(seed_) + 0x61746c61, threads_);
    atla_filter_ = nn::ObservationFilter(atla_env_->observation_size(), 10.0);
    atla_filter_.set_frozen(!update_filter_);
    atla_collector_ =
        std::make_unique<algorithms::RolloutCollector>(*atla_env_, atla_filter_, 10.0);
    ROS_INFO("actor %d: ATLA: the adversary's %d env copies made (eps %g)", actor_id_, envs_,
             policy.atla_eps);
  } else {
    nn::Matrix observations(atla_env_->size(), atla_env_->observation_size());
    for (int i = 0; i < atla_env_->size(); ++i) {
      auto& mdp = dynamic_cast<algorithms::AdversaryMdp&>(atla_env_->env(i));
      mdp.set_victim(victim);
      observations.row(i) = mdp.observation().transpose().cast<float>();
    }
    atla_collector_->replace_observations(observations);
  }
  atla_victim_ = holds;
}

void ActorNode::act_deterministic(const PolicySnapshot& policy, Rng& rng,
                                  const algorithms::Perturbation* hook) {
  // Off-policy: one credited chunk, then look for a newer policy and more credit. Streaming
  // (evaluation): ~steps_per_version steps, without noise when ~deterministic.
  const bool off_policy = mode_ == "off_policy";
  int left = off_policy ? chunk_steps_ : steps_per_version_ / envs_;
  const algorithms::OuOptions* noise = deterministic_ ? nullptr : &policy.exploration;
  const double epsilon = deterministic_ ? 0.0 : policy.epsilon;
  // The adversarial-training baseline's behaviour (training only).
  deterministic_collector_->set_adversarial_behaviour(
      off_policy && !deterministic_ ? policy.adv_ratio : 0.0, policy.adv_eps,
      std::max(1, policy.adv_steps));
  while (left > 0 && !stop_ && ros::ok()) {
    const int n = std::min(left, chunk_steps_);
    const algorithms::StepChunk chunk = deterministic_collector_->collect_steps(
        policy.policy.network, noise, off_policy && policy.warmup, n, rng, hook, epsilon);
    publish_chunk(chunk, policy);
    left -= n;
    std::lock_guard<std::mutex> lock(mutex_);
    if (latest_ && latest_->version != policy.version) break;
  }
}

void ActorNode::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status) {
  rejections_.report(status, "some messages were rejected or perturb calls failed");
  auth_.report(status);
  status.add("env_steps", steps_.load());
  status.add("chunks", chunks_.load());
  status.add("episodes", episodes_.load());
  status.add("policy_version", acting_version_.load());
  status.add("perturb_failures", perturb_failures_.load());
  status.add("perturb_calls", perturb_calls_.load());
  status.add("perturb_retries", perturb_retries_done_.load());
  status.add("perturb_local_calls", perturb_local_calls_.load());
  status.add("actor_epoch", epoch_);
  status.add("chunk_sequence", sequence_.load());
  // Mean round trip of a perturb call (one batch of envs observations), since the start.
  status.add("perturb_round_trip_us",
             perturb_calls_ > 0 ? 1e-3 * static_cast<double>(perturb_nanoseconds_.load()) /
                                      static_cast<double>(perturb_calls_.load())
                                : 0.0);
  // Of a call over TCP, the mean time inside roscpp's call (the rest is the hand-over to the
  // client's worker thread and back).
  const long service_calls = perturb_service_calls_.load();
  status.add("perturb_service_call_us",
             service_calls > 0 ? 1e-3 * static_cast<double>(perturb_service_nanoseconds_.load()) /
                                     static_cast<double>(service_calls)
                               : 0.0);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    status.add("learner_connected", learner_connected_ ? "yes" : "no");
    status.add("state", state_);
    if (!error_.empty()) status.add("error", error_);
  }
}

}  // namespace sa_rl::ros_bridge
