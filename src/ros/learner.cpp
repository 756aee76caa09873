#include "sa_rl/ros/learner.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <utility>

#include "sa_rl/PolicyParams.h"
#include "sa_rl/TrainStats.h"
#include "sa_rl/algorithms/adversary_mdp.h"
#include "sa_rl/algorithms/checkpoint.h"
#include "sa_rl/common/atomic_file.h"
#include "sa_rl/common/config.h"
#include "sa_rl/common/error.h"
#include "sa_rl/envs/env.h"
#include "sa_rl/ros/process.h"

namespace sa_rl::ros_bridge {

void LearnerNode::fatal(const std::string& what) {
  ROS_FATAL("learner: %s", what.c_str());
  throw InputError(what);
}

LearnerNode::LearnerNode(ros::NodeHandle nh, ros::NodeHandle pnh)
    : nh_(nh), pnh_(pnh), diagnostics_(nh, pnh) {
  route_core_log_to_rosconsole();
  std::string config_path;
  int seed = 0;
  bool resume = false;
  pnh_.param<std::string>("env", env_name_, "InvertedPendulum-v2");
  pnh_.param<std::string>("config", config_path, "");
  pnh_.param("iterations", iterations_, 100);
  pnh_.param("seed", seed, 0);
  pnh_.param<std::string>("checkpoint_dir", checkpoint_dir_, "");
  pnh_.param("checkpoint_every", checkpoint_every_, 1);
  pnh_.param("resume", resume, false);
  pnh_.param("stall_timeout", stall_timeout_, 5.0);
  pnh_.param("actor_timeout", actor_timeout_, 2.0);
  pnh_.param("start_after_subscribers", start_after_subscribers_, 0);
  pnh_.param("start_timeout", start_timeout_, 60.0);
  pnh_.param("allow_any_checkpoint_path", allow_any_checkpoint_path_, false);
  pnh_.param("exit_when_done", exit_when_done_, false);
  int steps_override = 0;
  pnh_.param("steps_per_iteration", steps_override, 0);
  std::string family;
  // "": the on-policy family, PPO or SA-PPO as the config says.
  pnh_.param<std::string>("algorithm", family, "");
  int total_steps = 0;
  pnh_.param("total_steps", total_steps, 0);
  // Recorded in the checkpoint: the actors' attack during training (the adversarially trained
  // baselines), so that results never count such a run as a vanilla one.
  std::string training_attack;
  double training_attack_eps = 0, training_attack_ratio = 1;
  pnh_.param<std::string>("training_attack", training_attack, "none");
  pnh_.param("training_attack_eps", training_attack_eps, 0.0);
  pnh_.param("training_attack_ratio", training_attack_ratio, 1.0);
  pnh_.param<std::string>("victim", victim_.victim, "");
  pnh_.param("victim_eps", victim_.eps, 0.0);
  pnh_.param("victim_deterministic", victim_.deterministic_victim, true);
  if (training_attack != "none")
    training_attack_ = {{"attack", training_attack},
                        {"eps", training_attack_eps},
                        {"ratio", training_attack_ratio}};
  if (!family.empty() && family != "ppo" && family != "sa_ppo" && family != "atla_ppo" &&
      family != "atla_sa_ppo" && !algorithms::is_off_policy_family(family))
    fatal(
        "~algorithm: expected ppo, sa_ppo, atla_ppo, atla_sa_ppo, ddpg, sa_ddpg, dqn or sa_dqn, "
        "got '" +
        family + "'");
  if (total_steps < 0) fatal("~total_steps: expected an integer >= 0 (0: the config's)");
  learner_epoch_ = draw_process_epoch();
  if (iterations_ < 1) fatal("~iterations: expected an integer >= 1");
  if (seed < 0) fatal("~seed: expected an integer >= 0");
  if (checkpoint_every_ < 1) fatal("~checkpoint_every: expected an integer >= 1");
  if (resume && checkpoint_dir_.empty()) fatal("~resume: needs ~checkpoint_dir");
  if (!(stall_timeout_ > 0)) fatal("~stall_timeout: expected a number of seconds > 0");
  if (!(actor_timeout_ > 0)) fatal("~actor_timeout: expected a number of seconds > 0");
  if (start_after_subscribers_ < 0)
    fatal("~start_after_subscribers: expected an integer >= 0 (0: admit actors at once)");
  if (!(start_timeout_ > 0)) fatal("~start_timeout: expected a number of seconds > 0");
  started_ = start_after_subscribers_ == 0;
  const bool off = algorithms::is_off_policy_family(family);
  if (off) {
    // The algorithm, its buffer and limiter (and the resumed state) before anything is served.
    start_off_policy(family, config_path, seed, total_steps, resume);
  } else {
    start_on_policy(family, config_path, seed, steps_override, resume);
  }
  // Started once nothing in the constructor can throw any more.
  checkpoint_thread_ = std::thread([this] { checkpoint_worker(); });
  policy_pub_ = nh_.advertise<PolicyParams>("policy", 1, true);
  stats_pub_ = nh_.advertise<TrainStats>("train_stats", 100, true);
  if (off) credits_pub_ = nh_.advertise<StepCredits>("step_credits", 10, true);
  rollout_sub_ = nh_.subscribe("rollouts", 1000, &LearnerNode::on_rollout, this,
                               ros::TransportHints().tcpNoDelay());
  status_sub_ = nh_.subscribe("actor_status", 100, &LearnerNode::on_status, this);
  save_srv_ = nh_.advertiseService("save_checkpoint", &LearnerNode::save_service, this);
  load_srv_ = nh_.advertiseService("load_checkpoint", &LearnerNode::load_service, this);
  diagnostics_.setHardwareID("sa_rl");
  diagnostics_.add("learner", this, &LearnerNode::diagnose);
  diagnostics_timer_ = nh_.createTimer(ros::Duration(1.0),
                                       [this](const ros::TimerEvent&) { diagnostics_.update(); });
  training_start_ = iteration_start_ = Clock::now();
  actors_timer_ = nh_.createWallTimer(ros::WallDuration(0.25),
                                      [this](const ros::WallTimerEvent&) { check_actors(); });
  if (off) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      publish_policy();
      publish_credits();
    }
    update_thread_ = std::thread([this] { off_policy_loop(); });
  } else {
    std::lock_guard<std::mutex> lock(mutex_);
    begin_iteration();
  }
  ROS_INFO("learner: epoch %lu, published policy version %lu; waiting for actors on %s",
           static_cast<unsigned long>(learner_epoch_), static_cast<unsigned long>(version_),
           status_sub_.getTopic().c_str());
  ROS_INFO("learner: ~start_after_subscribers = %d, ~start_timeout = %g s%s",
           start_after_subscribers_, start_timeout_,
           started_ ? "" : ": actors are admitted once train_stats has that many subscribers");
}

bool LearnerNode::start_gate_open() {
  if (started_) return true;
  const uint32_t subscribers = stats_pub_.getNumSubscribers();
  if (subscribers < static_cast<uint32_t>(start_after_subscribers_)) return false;
  started_ = true;
  training_start_ = iteration_start_ = Clock::now();  // the wait is not training time
  ROS_INFO("learner: %u subscribers on %s: admitting actors", subscribers,
           stats_pub_.getTopic().c_str());
  return true;
}

void LearnerNode::start_on_policy(const std::string& family, const std::string& config_path,
                                  int seed, int steps_override, bool resume) {
  const bool atla = family == "atla_ppo" || family == "atla_sa_ppo";
  try {
    if (atla) {
      // One file holds both policies' settings (config/atla_*/ENV.yaml).
      atla_ = std::make_unique<AtlaState>();
      if (!config_path.empty())
        atla_->config = algorithms::AtlaConfig::from_config(ConfigNode::load_file(config_path));
      config_ = atla_->config.agent;
    } else if (!config_path.empty()) {
      config_ = algorithms::PpoConfig::from_config(ConfigNode::load_file(config_path));
    }
    const std::string base = atla ? family.substr(5) : family;  // ppo or sa_ppo
    if (!family.empty() &&
        (base == "sa_ppo") != (config_.regularizer != algorithms::Regularizer::kNone)) {
      throw InputError((config_path.empty() ? std::string("(built-in defaults)") : config_path) +
                       (atla ? ": agent.regularizer" : ": regularizer") + ": algorithm " + family +
                       (base == "sa_ppo" ? " needs sgld or convex"
                                         : " trains without one; use " +
                                               (atla ? std::string("atla_sa_ppo") : "sa_ppo")));
    }
    if (steps_override < 0)
      throw InputError("~steps_per_iteration: expected an integer >= 0 (0: the config's)");
    if (steps_override > 0) config_.steps_per_iteration = steps_override;
    if (atla) {
      atla_->config.agent = config_;
      atla_->config.adversary.steps_per_iteration = config_.steps_per_iteration;
      if (!victim_.victim.empty() || !training_attack_.is_null())
        throw InputError("~algorithm " + family +
                         ": ATLA trains its own adversary (no ~victim, no ~training_attack)");
    }
    // With ~victim, the task is the victim's adversary MDP: this run trains the adversary.
    if (!victim_.victim.empty() &&
        (family == "sa_ppo" || algorithms::is_off_policy_family(family) ||
         config_.regularizer != algorithms::Regularizer::kNone || !training_attack_.is_null()))
      throw InputError("~victim: the adversary trains with algorithm ppo, unattacked");
    const auto env = algorithms::task_factory(env_name_, victim_)(envs::EnvOptions{});
    observation_size_ = env->observation_size();
    action_size_ = env->action_size();
  } catch (const InputError& e) {
    fatal(e.what());
  }
  if (!victim_.victim.empty()) {
    ROS_INFO("learner: training the adversary of ~victim = %s at ~victim_eps = %g (victim %s)",
             victim_.victim.c_str(), victim_.eps,
             victim_.deterministic_victim ? "deterministic" : "stochastic");
  }
  ROS_INFO(
      "learner: ~env = %s, ~config = %s, ~iterations = %d, ~seed = %d, ~checkpoint_dir = '%s', "
      "~checkpoint_every = %d, ~resume = %s, ~stall_timeout = %g s, ~actor_timeout = %g s, "
      "~allow_any_checkpoint_path = %s; %d steps per iteration",
      env_name_.c_str(), config_path.empty() ? "(built-in defaults)" : config_path.c_str(),
      iterations_, seed, checkpoint_dir_.c_str(), checkpoint_every_, resume ? "true" : "false",
      stall_timeout_, actor_timeout_, allow_any_checkpoint_path_ ? "true" : "false",
      config_.steps_per_iteration);
  learner_ =
      std::make_unique<algorithms::PpoLearner>(observation_size_, action_size_, config_, seed);
  iteration_steps_ = algorithms::OnPolicyIteration(config_.steps_per_iteration);
  filter_ = nn::ObservationFilter(observation_size_, config_.observation_clip);
  reward_scaler_ = algorithms::RewardScaler(config_.gamma);
  if (atla_) {
    const algorithms::AtlaConfig& c = atla_->config;
    atla_->schedule =
        algorithms::AtlaSchedule(iterations_, c.agent_iterations, c.adversary_iterations);
    // The adversary maps a state to one perturbation entry per dimension.
    atla_->learner = std::make_unique<algorithms::PpoLearner>(
        observation_size_, observation_size_, c.adversary,
        static_cast<uint64_t>(seed) ^ 0x6164766572736172ULL);
    atla_->filter = nn::ObservationFilter(observation_size_, c.adversary.observation_clip);
    atla_->reward_scaler = algorithms::RewardScaler(c.adversary.gamma);
    ROS_INFO(
        "learner: ATLA (%s): ~iterations = %d rounds of %d agent and %d adversary iterations (%ld "
        "in all), adversary eps %g, adversary policy lr %g, value lr %g, entropy %g, clip %g",
        family.c_str(), iterations_, c.agent_iterations, c.adversary_iterations,
        atla_->schedule.phases(), c.eps, c.adversary.policy_lr, c.adversary.value_lr,
        c.adversary.entropy_coeff, c.adversary.clip);
    iterations_ = static_cast<int>(atla_->schedule.phases());
  }
  if (resume) {
    try {
      load(checkpoint_dir_);
      restore_train_stats(checkpoint_dir_, iteration_);
      ROS_INFO("learner: resumed from %s at iteration %lu", checkpoint_dir_.c_str(),
               static_cast<unsigned long>(iteration_));
    } catch (const InputError& e) {
      fatal(std::string("~resume: ") + e.what());
    }
  }
}

std::string LearnerNode::algorithm_name() const {
  const std::string prefix = atla_ ? "atla_" : "";
  switch (config_.regularizer) {
    case algorithms::Regularizer::kSgld:
      return prefix + "sa_ppo_sgld";
    case algorithms::Regularizer::kConvex:
      return prefix + "sa_ppo_convex";
    default:
      return prefix + "ppo";
  }
}

bool LearnerNode::adversary_phase() const {
  return atla_ && iteration_ < static_cast<uint64_t>(iterations_) &&
         atla_->schedule.role(static_cast<long>(iteration_)) == algorithms::AtlaRole::kAdversary;
}

PolicySnapshot LearnerNode::snapshot() const {
  PolicySnapshot s;
  s.version = version_;
  s.algorithm = algorithm_name();
  s.policy.network = learner_->policy().mean;
  s.policy.log_std = learner_->policy().log_std;
  s.policy.observation_filter = filter_;
  s.value = learner_->value_function();
  if (atla_) {
    s.atla_role = algorithms::atla_role_name(adversary_phase() ? algorithms::AtlaRole::kAdversary
                                                               : algorithms::AtlaRole::kAgent);
    s.atla_adversary = nn::NetworkFile{};
    s.atla_adversary->network = atla_->learner->policy().mean;
    s.atla_adversary->log_std = atla_->learner->policy().log_std;
    s.atla_adversary->observation_filter = atla_->filter;
    s.atla_adversary_value = atla_->learner->value_function();
    s.atla_eps = atla_->config.eps;
  }
  return s;
}

void LearnerNode::publish_policy() {
  PolicyParams msg = to_msg(off_policy() ? off_policy_snapshot() : snapshot());
  msg.header.stamp = ros::Time::now();
  msg.learner_epoch = learner_epoch_;
  set_grants(msg, iteration_steps_.grants());
  policy_pub_.publish(msg);
}

algorithms::LiveActors LearnerNode::live_actors(const algorithms::StreamId* except) const {
  algorithms::LiveActors live;
  for (const auto& [stream, record] : actors_) {
    if (except == nullptr || stream != *except) live[stream] = record.envs;
  }
  return live;
}

void LearnerNode::begin_iteration() {
  iteration_steps_.begin(live_actors());
  regrants_this_iteration_ = 0;
  const Clock::time_point now = Clock::now();
  for (auto& [stream, record] : actors_) record.progress = now;
  publish_policy();
}

void LearnerNode::end_stream(const algorithms::StreamId& stream, const std::string& why,
                             const algorithms::LiveActors& takers) {
  // Its steps so far stay; what it still owed goes to `takers`.
  const long owed = iteration_steps_.granted(stream) - iteration_steps_.received(stream);
  const bool regranted = iteration_steps_.revoke(stream, takers);
  if (owed <= 0) return;
  ++regrants_this_iteration_;
  ROS_WARN(
      "learner: actor %u (epoch %lu) %s owing %ld of iteration %lu's steps; %s (%ld steps kept "
      "from it)",
      stream.actor, static_cast<unsigned long>(stream.epoch), why.c_str(), owed,
      static_cast<unsigned long>(iteration_ + 1),
      regranted ? "granted again" : "waiting for an actor to grant them to",
      iteration_steps_.received(stream));
  const Clock::time_point now = Clock::now();
  for (auto& [s, record] : actors_) record.progress = now;
  publish_policy();
}

void LearnerNode::admit_actor(const algorithms::StreamId& stream, int envs, Clock::time_point now) {
  for (auto old = actors_.begin(); old != actors_.end();) {
    if (old->first.actor == stream.actor) {
      old = remove_actor(old, "was replaced by a new process");
    } else {
      ++old;
    }
  }
  actors_[stream] = {envs, now, now};
}

std::map<algorithms::StreamId, LearnerNode::ActorRecord>::iterator LearnerNode::remove_actor(
    std::map<algorithms::StreamId, ActorRecord>::iterator it, const char* why) {
  const algorithms::StreamId gone = it->first;
  it = actors_.erase(it);
  ++deaths_;
  if (off_policy()) {
    credits_.leave(gone);  // its unused credit returns to the others
    sequences_.forget(gone);
    ROS_WARN("learner: actor %u (epoch %lu) %s; its credit goes to the %zu others", gone.actor,
             static_cast<unsigned long>(gone.epoch), why, actors_.size());
    redistribute_credits();
    return it;
  }
  end_stream(gone, why, live_actors());
  sequences_.forget(gone);
  last_sequence_.erase(gone);
  return it;
}

void LearnerNode::on_status(const ActorStatus::ConstPtr& msg) {
  try {
    std::lock_guard<std::mutex> lock(mutex_);
    if (failed_ || done_ || (!off_policy() && iteration_ >= static_cast<uint64_t>(iterations_)))
      return;
    const algorithms::StreamId stream{msg->actor_id, msg->actor_epoch};
    if (msg->state == "failed") {
      failed_ = true;
      ROS_FATAL("learner: actor %u failed (%s); training stops at iteration %lu", msg->actor_id,
                msg->error.c_str(), static_cast<unsigned long>(iteration_));
      request_exit(3);
      return;
    }
    if (!start_gate_open()) return;  // its next status (2 Hz) is heard again
    if (off_policy()) {
      off_policy_join(stream, *msg);
      return;
    }
    if (msg->envs == 0 || config_.steps_per_iteration % static_cast<int>(msg->envs) != 0) {
      rejections_.reject("actor_status.envs",
                         "actor " + std::to_string(msg->actor_id) + " has " +
                             std::to_string(msg->envs) + " env copies, which do not divide " +
                             std::to_string(config_.steps_per_iteration) + " steps");
      return;
    }
    const Clock::time_point now = Clock::now();
    auto it = actors_.find(stream);
    if (it != actors_.end()) {
      it->second.heard = now;
      return;
    }
    admit_actor(stream, static_cast<int>(msg->envs), now);
    ROS_INFO("learner: actor %u (epoch %lu, %u env copies) joined; %zu live", stream.actor,
             static_cast<unsigned long>(stream.epoch), msg->envs, actors_.size());
    // It shares what is still to come of this version (whatever waited for an actor included).
    if (iteration_steps_.rebalance(live_actors())) {
      ++regrants_this_iteration_;
      publish_policy();
    }
  } catch (const std::exception& e) {
    rejections_.reject("exception.actor_status", e.what());
  }
}

void LearnerNode::check_actors() {
  try {
    std::lock_guard<std::mutex> lock(mutex_);
    if (failed_ || done_ || (!off_policy() && iteration_ >= static_cast<uint64_t>(iterations_)))
      return;
    const Clock::time_point now = Clock::now();
    auto seconds = [&](Clock::time_point t) {
      return std::chrono::duration<double>(now - t).count();
    };
    if (!start_gate_open() && seconds(training_start_) > start_timeout_) {
      failed_ = true;
      ROS_FATAL(
          "learner: ~start_after_subscribers = %d: %u subscribers on %s after %g s "
          "(~start_timeout); training does not start",
          start_after_subscribers_, stats_pub_.getNumSubscribers(), stats_pub_.getTopic().c_str(),
          start_timeout_);
      request_exit(3);
      return;
    }
    for (auto it = actors_.begin(); it != actors_.end();) {
      if (seconds(it->second.heard) > actor_timeout_) {
        ROS_WARN("learner: actor %u (epoch %lu) silent for %.1f s: taken as dead", it->first.actor,
                 static_cast<unsigned long>(it->first.epoch), seconds(it->second.heard));
        it = remove_actor(it, "died");
      } else {
        ++it;
      }
    }
    if (off_policy()) return;  // no grants to stall on
    // Alive but not delivering (a lost chunk, a hung adversary): give its share to the others.
    for (const algorithms::StreamId& stream : iteration_steps_.streams_owing()) {
      auto it = actors_.find(stream);
      if (it == actors_.end() || seconds(it->second.progress) <= stall_timeout_) continue;
      ++stalls_;
      // Alone, it gets its remainder again (a lost chunk); otherwise the others take it.
      end_stream(stream,
                 "delivered nothing for " + std::to_string(seconds(it->second.progress)) + " s",
                 actors_.size() == 1 ? live_actors() : live_actors(&stream));
    }
  } catch (const std::exception& e) {
    rejections_.reject("exception.check_actors", e.what());
  }
}

void LearnerNode::on_rollout(const Rollout::ConstPtr& msg) {
  try {
    take_rollout(*msg);
  } catch (const std::exception& e) {
    rejections_.reject("exception.rollout", e.what());
  }
}

void LearnerNode::take_rollout(const Rollout& msg) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (failed_ || done_ || (!off_policy() && iteration_ >= static_cast<uint64_t>(iterations_)))
    return;  // training is over
  algorithms::StepChunk chunk;
  try {
    chunk = chunk_from_msg(msg);
  } catch (const InputError& e) {
    rejections_.reject("rollout", e.what());
    return;
  }
  // ATLA's adversary acts with one perturbation entry per observation entry.
  const int actions = adversary_phase() ? observation_size_ : action_size_;
  if (static_cast<int>(msg.observation_size) != observation_size_ ||
      static_cast<int>(msg.action_size) != actions) {
    rejections_.reject("rollout",
                       "observation/action sizes " + std::to_string(msg.observation_size) + "/" +
                           std::to_string(msg.action_size) + " do not match " + env_name_);
    return;
  }
  if (msg.learner_epoch != learner_epoch_) {
    rejections_.reject("stale_epoch", "a rollout for learner epoch " +
                                          std::to_string(msg.learner_epoch) + ", this one is " +
                                          std::to_string(learner_epoch_));
    return;
  }
  const algorithms::StreamId stream{msg.actor_id, msg.actor_epoch};
  if (!sequences_.accept(stream, msg.sequence)) {
    rejections_.reject("duplicate_rollout", "actor " + std::to_string(msg.actor_id) + " chunk " +
                                                std::to_string(msg.sequence) +
                                                " again (or out of order)");
    return;
  }
  if (off_policy()) {
    take_off_policy_rollout(stream, std::move(chunk));
    return;
  }
  if (msg.policy_version != version_) {
    rejections_.reject("stale_rollout", "policy version " + std::to_string(msg.policy_version) +
                                            ", current " + std::to_string(version_));
    return;
  }
  switch (iteration_steps_.add(stream, msg.sequence, std::move(chunk))) {
    case algorithms::OnPolicyIteration::Verdict::kNoGrant:
      rejections_.reject("ungranted_rollout", "actor " + std::to_string(msg.actor_id) +
                                                  " has no grant in version " +
                                                  std::to_string(version_));
      return;
    case algorithms::OnPolicyIteration::Verdict::kOverGrant:
      rejections_.reject("over_grant_rollout",
                         "actor " + std::to_string(msg.actor_id) + " sent more steps than granted");
      return;
    case algorithms::OnPolicyIteration::Verdict::kAccepted:
      break;
  }
  auto it = actors_.find(stream);
  if (it != actors_.end()) it->second.progress = Clock::now();
  if (iteration_steps_.complete()) {
    // Heartbeats wait in the queue while this thread updates and checkpoints: the time it was
    // deaf does not count as the actors' silence (a convex Humanoid update outlasts
    // ~actor_timeout, and every actor was taken as dead after each iteration).
    const Clock::time_point deaf_from = Clock::now();
    run_iteration();
    excuse_silence_since(deaf_from);
  }
}

void LearnerNode::excuse_silence_since(Clock::time_point deaf_from) {
  const Clock::time_point now = Clock::now();
  const Clock::duration deaf = now - deaf_from;
  for (auto& [stream, actor] : actors_) {
    if (actor.heard <= deaf_from) actor.heard = std::min(now, actor.heard + deaf);
  }
}

void LearnerNode::run_iteration() {
  // Raw observations update the filter in stream order, then chunk order (deterministic). Each
  // segment is consecutive steps of one actor process: GAE and the reward filter per stream.
  // ATLA: this iteration trains the agent or the adversary, each with its own filter, reward
  // filter and stream history.
  const bool adversary = adversary_phase();
  algorithms::PpoLearner& learner = adversary ? *atla_->learner : *learner_;
  nn::ObservationFilter& filter = adversary ? atla_->filter : filter_;
  algorithms::RewardScaler& reward_scaler = adversary ? atla_->reward_scaler : reward_scaler_;
  std::map<algorithms::StreamId, uint64_t>& last_sequence =
      adversary ? atla_->last_sequence : last_sequence_;
  const algorithms::PpoConfig& config = adversary ? atla_->config.adversary : config_;
  double progress = static_cast<double>(iteration_) / iterations_,
         progress_step = 1.0 / iterations_;
  if (atla_) {
    const long phase = static_cast<long>(iteration_);
    progress = atla_->schedule.progress(phase);
    progress_step = 1.0 / static_cast<double>(atla_->schedule.total(atla_->schedule.role(phase)));
  }
  std::vector<algorithms::PpoBatch> batches;
  double returns = 0;
  unsigned episodes = 0;
  const long steps = iteration_steps_.received();
  std::vector<algorithms::OnPolicyIteration::Segment> segments = iteration_steps_.take_segments();
  std::set<algorithms::StreamId> streams;
  for (algorithms::OnPolicyIteration::Segment& segment : segments) {
    for (const algorithms::StepChunk& c : segment.chunks) {
      for (const envs::FinishedEpisode& e : c.finished) {
        returns += e.episode_return;
        ++episodes;
      }
    }
    streams.insert(segment.stream);
    // A segment that does not continue the stream's last one: its trajectories restart.
    const auto last = last_sequence.find(segment.stream);
    if (last != last_sequence.end() && segment.first_sequence != last->second + 1)
      reward_scaler.forget(segment.stream.group());
    last_sequence[segment.stream] = segment.first_sequence + segment.chunks.size() - 1;
    batches.push_back(algorithms::learner_batch(segment.chunks, segment.stream.group(), filter,
                                                reward_scaler, config));
  }
  const algorithms::PpoBatch batch = algorithms::concatenate(batches);
  const auto update_start = std::chrono::steady_clock::now();
  const algorithms::PpoStats stats = learner.update(batch, progress, progress_step);
  const auto now = std::chrono::steady_clock::now();
  env_steps_ += static_cast<uint64_t>(steps);
  ++iteration_;
  ++version_;
  const double seconds = std::chrono::duration<double>(now - iteration_start_).count();
  TrainStats s;
  s.header.stamp = ros::Time::now();
  s.iteration = iteration_;
  s.policy_version = version_;
  s.env_steps = env_steps_;
  s.steps_per_second = static_cast<double>(steps) / std::max(seconds, 1e-9);
  s.mean_return = episodes > 0 ? returns / episodes : std::nan("");
  s.episodes = episodes;
  s.policy_loss = stats.policy_loss;
  s.value_loss = stats.value_loss;
  s.entropy = stats.entropy;
  s.approx_kl = stats.approx_kl;
  s.clip_fraction = stats.clip_fraction;
  s.update_seconds = std::chrono::duration<double>(now - update_start).count();
  s.sa_regularizer = stats.regularizer;
  s.sa_eps = stats.robust_eps;
  s.sa_seconds = stats.regularizer_seconds;
  s.actors = static_cast<uint32_t>(streams.size());
  s.regrants = static_cast<uint32_t>(regrants_this_iteration_);
  s.checkpoint_seconds = checkpoint_seconds_;
  if (atla_) s.atla_role = adversary ? "adversary" : "agent";
  {
    std::lock_guard<std::mutex> lock(checkpoint_mutex_);
    s.checkpoint_write_seconds = checkpoint_write_seconds_;
  }
  stats_pub_.publish(s);
  record_train_stats(s);
  progress_rate_.add(seconds, 1);
  const double eta = progress_rate_.seconds_for(static_cast<double>(iterations_) -
                                                static_cast<double>(iteration_));
  const std::string sa = config.regularizer == algorithms::Regularizer::kNone
                             ? std::string()
                             : ", SA regularizer " + std::to_string(stats.regularizer) +
                                   " at eps " + std::to_string(stats.robust_eps);
  const std::string role = atla_ ? std::string(adversary ? " (ATLA adversary: the return is the "
                                                           "negated task return)"
                                                         : " (ATLA agent, perturbed by samples "
                                                           "of its adversary)")
                                 : std::string();
  ROS_INFO(
      "learner: iteration %lu/%d%s, %lu env steps, %.0f steps/s, mean return %.1f (%u "
      "episodes)%s, ETA %.0f s",
      static_cast<unsigned long>(iteration_), iterations_, role.c_str(),
      static_cast<unsigned long>(env_steps_), s.steps_per_second, s.mean_return, episodes,
      sa.c_str(), eta);
  if (!checkpoint_dir_.empty() &&
      (iteration_ % checkpoint_every_ == 0 || iteration_ == static_cast<uint64_t>(iterations_))) {
    // On the training thread only the copy; the files are written in the background (the last
    // iteration's before the node reports done, so a finished run's checkpoint is complete).
    const auto checkpoint_start = Clock::now();
    save_in_background(checkpoint_dir_);
    checkpoint_seconds_ = std::chrono::duration<double>(Clock::now() - checkpoint_start).count();
    if (iteration_ == static_cast<uint64_t>(iterations_)) wait_for_checkpoints();
  }
  if (iteration_ < static_cast<uint64_t>(iterations_)) {
    begin_iteration();
  } else {
    ROS_INFO("learner: done after %d iterations (%.1f s)", iterations_,
             std::chrono::duration<double>(Clock::now() - training_start_).count());
    iteration_steps_.begin({});
    publish_policy();
    if (exit_when_done_) {
      // A moment for the certifier and a recorder to take the final version, then end the run.
      exit_timer_ = nh_.createTimer(
          ros::Duration(2.0), [](const ros::TimerEvent&) { ros::requestShutdown(); }, true);
    }
  }
  iteration_start_ = Clock::now();
}

namespace {

struct AdamState {
  std::vector<float> m, v;
  long steps = 0;
};

AdamState adam_from_json(const nlohmann::json& j, const nn::Adam& adam, const std::string& where) {
  try {
    AdamState a{j.at("m").get<std::vector<float>>(), j.at("v").get<std::vector<float>>(),
                j.at("steps").get<long>()};
    if (a.m.size() != adam.first_moment().size() || a.v.size() != a.m.size())
      throw InputError(where + ": optimizer moments of the wrong size");
    if (a.steps < 0) throw InputError(where + ": negative step count");
    return a;
  } catch (const nlohmann::json::exception& e) {
    throw InputError(where + ": " + e.what());
  }
}

}  // namespace

namespace {

// A PPO policy as its checkpoint files hold it: the Gaussian with its filter, the value network,
// the three Adam states (policy mean, log std, value). (AdamState: CheckpointData's.)
template <typename AdamState>
void capture_ppo(const algorithms::PpoLearner& learner, const nn::ObservationFilter& filter,
                 nn::NetworkFile& policy, nn::NetworkFile& value, AdamState (&adam)[3]) {
  policy.network = learner.policy().mean;
  policy.log_std = learner.policy().log_std;
  policy.observation_filter = filter;
  value.network = learner.value_function();
  const auto optimizers = learner.optimizers();
  for (int k = 0; k < 3; ++k)
    adam[k] = {optimizers[k]->steps(), optimizers[k]->first_moment(),
               optimizers[k]->second_moment()};
}

}  // namespace

LearnerNode::CheckpointData LearnerNode::capture() const {
  CheckpointData d;
  capture_ppo(*learner_, filter_, d.policy, d.value, d.adam);
  d.reward_scaler = reward_scaler_.state();
  d.version = version_;
  d.iteration = iteration_;
  d.env_steps = env_steps_;
  d.env = env_name_;
  d.algorithm = algorithm_name();
  d.training_attack = training_attack_;
  if (!victim_.victim.empty()) {
    d.adversary_of = {{"victim", victim_.victim},
                      {"eps", victim_.eps},
                      {"deterministic", victim_.deterministic_victim}};
  }
  d.train_stats_csv = train_stats_csv_;
  if (atla_) {
    CheckpointData::Atla a;
    capture_ppo(*atla_->learner, atla_->filter, a.policy, a.value, a.adam);
    a.reward_scaler = atla_->reward_scaler.state();
    a.iterations = static_cast<uint64_t>(atla_->schedule.done_before(
        algorithms::AtlaRole::kAdversary, static_cast<long>(iteration_)));
    const algorithms::AtlaConfig& c = atla_->config;
    a.settings = {
        {"eps", c.eps},
        {"rounds", atla_->schedule.rounds()},
        {"agent_iterations", c.agent_iterations},
        {"adversary_iterations", c.adversary_iterations},
        {"agent_iterations_done",
         atla_->schedule.done_before(algorithms::AtlaRole::kAgent, static_cast<long>(iteration_))},
        {"adversary_iterations_done", a.iterations},
        {"adversary", "adversary"}};
    d.atla = std::move(a);
  }
  return d;
}

void LearnerNode::record_train_stats(const TrainStats& stats) {
  if (train_stats_csv_.empty()) train_stats_csv_ = ros_bridge::train_stats_csv_header();
  const double seconds =
      train_seconds_before_ + std::chrono::duration<double>(Clock::now() - training_start_).count();
  train_stats_csv_ += ros_bridge::train_stats_csv_row(stats, seconds);
}

void LearnerNode::restore_train_stats(const std::string& dir, uint64_t up_to) {
  train_stats_csv_.clear();
  std::ifstream in(dir + "/train_stats.csv");
  std::string line;
  if (!in || !std::getline(in, line) || line + "\n" != ros_bridge::train_stats_csv_header())
    return;  // none (a checkpoint from before the file existed) or of another layout: start anew
  train_stats_csv_ = line + "\n";
  while (std::getline(in, line)) {
    const size_t comma = line.find(',');
    if (comma == std::string::npos) continue;
    uint64_t iteration = 0;
    try {
      iteration = std::stoull(line.substr(0, comma));
    } catch (const std::exception&) {
      ROS_WARN("learner: %s/train_stats.csv: a malformed row; the curve is kept up to it",
               dir.c_str());
      break;
    }
    if (iteration > up_to) break;
    train_stats_csv_ += line + "\n";
    // The 4th column: seconds of training so far.
    size_t at = comma;
    for (int k = 0; k < 2 && at != std::string::npos; ++k) at = line.find(',', at + 1);
    if (at != std::string::npos) train_seconds_before_ = std::atof(line.c_str() + at + 1);
  }
}

namespace {

// (AdamState: CheckpointData's, private to the node.)
template <typename AdamState>
nlohmann::json optimizer_json(const AdamState (&adam)[3]) {
  auto one = [](const AdamState& a) {
    return nlohmann::json{{"steps", a.steps}, {"m", a.m}, {"v", a.v}};
  };
  return {{"policy", one(adam[0])}, {"log_std", one(adam[1])}, {"value", one(adam[2])}};
}

// policy.json, value.json and optimizer.json of a PPO policy into `dir`.
template <typename AdamState>
void write_ppo_files(const std::string& dir, const nn::NetworkFile& policy,
                     const nn::NetworkFile& value, const AdamState (&adam)[3]) {
  nn::save_network_file(dir + "/policy.json", policy);
  nn::save_network_file(dir + "/value.json", value);
  write_file_atomically(dir + "/optimizer.json", optimizer_json(adam).dump() + "\n");
}

nlohmann::json reward_scaler_json(const algorithms::RewardScaler::State& r) {
  nlohmann::json returns = nlohmann::json::array();
  for (const auto& [key, g] : r.returns) returns.push_back({key.first, key.second, g});
  return {{"count", r.count}, {"mean", r.mean}, {"m2", r.m2}, {"returns", returns}};
}

}  // namespace

void LearnerNode::write_checkpoint(const std::string& dir, const CheckpointData& d) {
  nlohmann::json state = {
      {"version", d.version},           {"iteration", d.iteration},
      {"env_steps", d.env_steps},       {"env", d.env},
      {"algorithm", d.algorithm},       {"training_attack", d.training_attack},
      {"adversary_of", d.adversary_of}, {"reward_scaler", reward_scaler_json(d.reward_scaler)}};
  if (d.atla) state["atla"] = d.atla->settings;
  // One unit: a reader (resume, the evaluator) never mixes files of two iterations.
  replace_directory_atomically(dir, [&](const std::string& staging) {
    write_ppo_files(staging, d.policy, d.value, d.adam);
    write_file_atomically(staging + "/state.json", state.dump(1) + "\n");
    if (!d.train_stats_csv.empty())
      write_file_atomically(staging + "/train_stats.csv", d.train_stats_csv);
    if (d.atla) {
      // ATLA's adversary: a checkpoint of its own (attack optimal serves it from this
      // directory; the agent's resume reads it back).
      const std::string a = staging + "/adversary";
      std::filesystem::create_directories(a);
      write_ppo_files(a, d.atla->policy, d.atla->value, d.atla->adam);
      const nlohmann::json adversary_state = {
          {"version", d.version},
          {"iteration", d.atla->iterations},
          {"env_steps", d.env_steps},
          {"env", d.env},
          {"algorithm", "ppo"},
          {"training_attack", nullptr},
          {"adversary_of", {{"atla", d.algorithm}, {"eps", d.atla->settings["eps"]}}},
          {"reward_scaler", reward_scaler_json(d.atla->reward_scaler)}};
      write_file_atomically(a + "/state.json", adversary_state.dump(1) + "\n");
    }
  });
}

LearnerNode::CheckpointJob LearnerNode::checkpoint_job() const {
  if (off_policy()) return off_policy_checkpoint_job();
  return [data = capture()](const std::string& dir) { write_checkpoint(dir, data); };
}

std::string LearnerNode::save(const std::string& dir) {
  wait_for_checkpoints();
  checkpoint_job()(dir);
  return dir;
}

void LearnerNode::save_in_background(const std::string& dir) {
  // The previous iteration's write must be done first (it is, unless the disk is slower than an
  // iteration; the wait then shows in checkpoint_seconds): a resume loses at most one iteration.
  submit_checkpoint(dir, checkpoint_job());
}

void LearnerNode::submit_checkpoint(const std::string& dir, CheckpointJob job) {
  std::unique_lock<std::mutex> lock(checkpoint_mutex_);
  checkpoint_changed_.wait(lock, [&] { return !pending_checkpoint_ && !checkpoint_writing_; });
  pending_checkpoint_.emplace(dir, std::move(job));
  checkpoint_changed_.notify_all();
}

void LearnerNode::wait_for_checkpoints() {
  std::unique_lock<std::mutex> lock(checkpoint_mutex_);
  checkpoint_changed_.wait(lock, [&] { return !pending_checkpoint_ && !checkpoint_writing_; });
}

void LearnerNode::checkpoint_worker() {
  std::unique_lock<std::mutex> lock(checkpoint_mutex_);
  for (;;) {
    checkpoint_changed_.wait(lock, [&] { return pending_checkpoint_ || stop_checkpoints_; });
    if (!pending_checkpoint_) return;  // stopping, nothing left to write
    auto [dir, job] = std::move(*pending_checkpoint_);
    pending_checkpoint_.reset();
    checkpoint_writing_ = true;
    lock.unlock();
    const auto start = Clock::now();
    try {
      job(dir);
    } catch (const std::exception& e) {
      ROS_ERROR("learner: checkpoint to %s failed: %s", dir.c_str(), e.what());
    }
    lock.lock();
    checkpoint_write_seconds_ = std::chrono::duration<double>(Clock::now() - start).count();
    checkpoint_writing_ = false;
    checkpoint_changed_.notify_all();
  }
}

LearnerNode::~LearnerNode() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_updates_ = true;
    data_arrived_.notify_all();
  }
  if (update_thread_.joinable()) update_thread_.join();
  if (eval_thread_.joinable()) eval_thread_.join();
  {
    std::lock_guard<std::mutex> lock(checkpoint_mutex_);
    stop_checkpoints_ = true;  // the pending write, if any, still happens
    checkpoint_changed_.notify_all();
  }
  if (checkpoint_thread_.joinable()) checkpoint_thread_.join();
}

namespace {

// A PPO policy's checkpoint (policy, value, optimizer, reward filter) read into copies of the
// learner's current state; checked whole before anything of the learner changes.
struct PpoRoleFromDisk {
  algorithms::PpoLearner learner;
  algorithms::RewardScaler scaler;
  std::optional<nn::ObservationFilter> filter;
  uint64_t version = 0, iteration = 0, env_steps = 0;
};

PpoRoleFromDisk read_ppo_role(const std::string& dir, const algorithms::PpoLearner& current,
                              const algorithms::RewardScaler& current_scaler, int observations,
                              int actions, const std::string& env) {
  const algorithms::Checkpoint checkpoint = algorithms::read_checkpoint(dir);
  const nlohmann::json& state = checkpoint.state;
  const nn::NetworkFile& policy = checkpoint.policy.policy;
  const nlohmann::json& optimizer = checkpoint.optimizer;
  const std::string where = dir + "/optimizer.json";
  if (optimizer.is_null()) throw InputError(where + ": missing");
  if (!state.contains("iteration") || !state["iteration"].is_number_unsigned() ||
      !state.contains("env_steps") || !state["env_steps"].is_number_unsigned())
    throw InputError(dir + "/state.json: expected version, iteration and env_steps");
  if (!checkpoint.env.empty() && checkpoint.env != env)
    throw InputError(dir + ": a checkpoint of " + checkpoint.env + ", not " + env);
  if (!checkpoint.policy.value) throw InputError(dir + "/value.json: missing");
  if (policy.network.input_size() != observations || policy.network.output_size() != actions ||
      static_cast<int>(policy.log_std.size()) != actions ||
      checkpoint.policy.value->input_size() != observations)
    throw InputError(dir + ": its networks do not fit " + env);
  if (!optimizer.is_object() || !optimizer.contains("policy") || !optimizer.contains("log_std") ||
      !optimizer.contains("value"))
    throw InputError(where + ": expected policy, log_std and value");
  // The optimizers' sizes follow the networks: check against a learner holding the new ones.
  PpoRoleFromDisk out{current,
                      current_scaler,
                      policy.observation_filter,
                      checkpoint.policy.version,
                      state["iteration"].get<uint64_t>(),
                      state["env_steps"].get<uint64_t>()};
  out.learner.restore({policy.network, policy.log_std}, *checkpoint.policy.value);
  const auto optimizers = out.learner.optimizers();
  const AdamState adam_policy = adam_from_json(optimizer["policy"], *optimizers[0], where);
  const AdamState adam_log_std = adam_from_json(optimizer["log_std"], *optimizers[1], where);
  const AdamState adam_value = adam_from_json(optimizer["value"], *optimizers[2], where);
  if (state.contains("reward_scaler")) {
    try {
      const nlohmann::json& j = state["reward_scaler"];
      algorithms::RewardScaler::State rs;
      rs.count = j.at("count").get<uint64_t>();
      rs.mean = j.at("mean").get<double>();
      rs.m2 = j.at("m2").get<double>();
      for (const auto& r : j.at("returns"))
        rs.returns.push_back(
            {{r.at(0).get<uint64_t>(), r.at(1).get<int>()}, r.at(2).get<double>()});
      out.scaler.restore(rs);
    } catch (const std::exception& e) {
      throw InputError(dir + "/state.json: reward_scaler: " + e.what());
    }
  }
  optimizers[0]->restore(adam_policy.m, adam_policy.v, adam_policy.steps);
  optimizers[1]->restore(adam_log_std.m, adam_log_std.v, adam_log_std.steps);
  optimizers[2]->restore(adam_value.m, adam_value.v, adam_value.steps);
  if (out.filter) out.filter->set_frozen(false);
  return out;
}

}  // namespace

void LearnerNode::load(const std::string& dir) {
  // Everything is read and checked before anything is changed: a bad checkpoint loses nothing.
  PpoRoleFromDisk agent =
      read_ppo_role(dir, *learner_, reward_scaler_, observation_size_, action_size_, env_name_);
  std::optional<PpoRoleFromDisk> adversary;
  if (atla_) {
    if (!std::filesystem::is_directory(dir + "/adversary"))
      throw InputError(dir + ": not an ATLA checkpoint (no adversary/ beside the agent)");
    adversary = read_ppo_role(dir + "/adversary", *atla_->learner, atla_->reward_scaler,
                              observation_size_, observation_size_, env_name_);
  }
  *learner_ = std::move(agent.learner);
  reward_scaler_ = std::move(agent.scaler);
  if (agent.filter) filter_ = *agent.filter;
  filter_.set_frozen(false);
  version_ = agent.version;
  iteration_ = agent.iteration;
  env_steps_ = agent.env_steps;
  if (adversary) {
    *atla_->learner = std::move(adversary->learner);
    atla_->reward_scaler = std::move(adversary->scaler);
    if (adversary->filter) atla_->filter = *adversary->filter;
    atla_->filter.set_frozen(false);
  }
}

std::string LearnerNode::checkpoint_path(const std::string& requested) const {
  namespace fs = std::filesystem;
  const std::string path = requested.empty() ? checkpoint_dir_ : requested;
  if (path.empty()) return "";
  if (allow_any_checkpoint_path_) return path;
  if (checkpoint_dir_.empty()) return "";
  // Under ~checkpoint_dir (itself included), after resolving "..", symlinks and relative parts.
  std::error_code ec;
  const fs::path root = fs::weakly_canonical(fs::absolute(checkpoint_dir_), ec);
  if (ec) return "";
  const fs::path target = fs::weakly_canonical(fs::absolute(path), ec);
  if (ec) return "";
  auto r = root.begin();
  auto t = target.begin();
  for (; r != root.end(); ++r, ++t) {
    if (t == target.end() || *r != *t) return "";
  }
  return target.string();
}

bool LearnerNode::save_service(SaveCheckpoint::Request& req, SaveCheckpoint::Response& res) {
  try {
    std::lock_guard<std::mutex> lock(mutex_);
    const std::string dir = checkpoint_path(req.path);
    if (dir.empty()) {
      res.ok = false;
      res.error = checkpoint_dir_.empty() && req.path.empty()
                      ? "no path given and no ~checkpoint_dir set"
                      : "path '" + req.path + "' is not under ~checkpoint_dir ('" +
                            checkpoint_dir_ + "'; ~allow_any_checkpoint_path allows any)";
      rejections_.reject("save_checkpoint.path", res.error);
      return true;
    }
    res.path = save(dir);
    res.ok = true;
    res.policy_version = version_;
  } catch (const std::exception& e) {
    res.ok = false;
    res.error = e.what();
  }
  return true;
}

bool LearnerNode::load_service(LoadCheckpoint::Request& req, LoadCheckpoint::Response& res) {
  try {
    std::lock_guard<std::mutex> lock(mutex_);
    const std::string dir = checkpoint_path(req.path);
    if (dir.empty()) {
      res.ok = false;
      res.error = "path '" + req.path + "' is not under ~checkpoint_dir ('" + checkpoint_dir_ +
                  "'; ~allow_any_checkpoint_path allows any)";
      rejections_.reject("load_checkpoint.path", res.error);
      return true;
    }
    if (off_policy()) {
      load_off_policy(dir);
      res.ok = true;
      res.policy_version = version_;
      return true;
    }
    load(dir);
    res.ok = true;
    res.policy_version = version_;
    begin_iteration();
  } catch (const std::exception& e) {
    res.ok = false;
    res.error = e.what();
  }
  return true;
}

void LearnerNode::diagnose(diagnostic_updater::DiagnosticStatusWrapper& status) {
  rejections_.report(status, "some rollouts were rejected");
  std::lock_guard<std::mutex> lock(mutex_);
  status.add("iteration", iteration_);
  status.add("policy_version", version_);
  status.add("env_steps", env_steps_);
  status.add("learner_epoch", learner_epoch_);
  status.add("received_steps", iteration_steps_.received());
  status.add("unassigned_steps", iteration_steps_.unassigned());
  status.add("live_actors", actors_.size());
  status.add("actor_deaths", deaths_);
  status.add("stalls", stalls_);
  status.add("last_checkpoint_seconds", checkpoint_seconds_);
  {
    std::lock_guard<std::mutex> checkpoint_lock(checkpoint_mutex_);
    status.add("last_checkpoint_write_seconds", checkpoint_write_seconds_);
  }
  if (failed_) status.summary(diagnostic_msgs::DiagnosticStatus::ERROR, "an actor failed");
}

}  // namespace sa_rl::ros_bridge
