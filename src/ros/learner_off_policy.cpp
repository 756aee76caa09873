// The learner node's off-policy family (DDPG/SA-DDPG): replay, rate limiter, step credits,
// the update thread, reports and checkpoints. The rest of the node (actor liveness, sequence
// checks, services, the checkpoint writer) is shared with the on-policy family (learner.cpp).

#include <cmath>
#include <nlohmann/json.hpp>

#include "sa_rl/TrainStats.h"
#include "sa_rl/common/atomic_file.h"
#include "sa_rl/common/config.h"
#include "sa_rl/common/error.h"
#include "sa_rl/envs/env.h"
#include "sa_rl/ros/learner.h"
#include "sa_rl/ros/process.h"

namespace sa_rl::ros_bridge {

namespace {

nlohmann::json adam_json(const nn::Adam& a) {
  return {{"steps", a.steps()}, {"m", a.first_moment()}, {"v", a.second_moment()}};
}

}  // namespace

void LearnerNode::start_off_policy(const std::string& family, const std::string& config_path,
                                   int seed, int64_t total_steps, bool resume) {
  try {
    const auto env = envs::make_env(env_name_);
    observation_size_ = env->observation_size();
    action_size_ = env->action_size();
    std::optional<ConfigNode> config;
    if (!config_path.empty()) config = ConfigNode::load_file(config_path);
    off_policy_ = algorithms::make_off_policy_algorithm(family, config ? &*config : nullptr,
                                                        algorithms::OffPolicyTask::of(*env),
                                                        static_cast<uint64_t>(seed));
  } catch (const InputError& e) {
    fatal(e.what());
  }
  const algorithms::OffPolicySettings& o = off_policy_->settings();
  total_steps_ = total_steps > 0 ? total_steps : o.total_steps;
  replay_ = std::make_unique<algorithms::ReplayBuffer>(o.replay_capacity, observation_size_,
                                                       action_size_);
  if (o.prioritized)
    priorities_ = std::make_unique<algorithms::PrioritizedSampler>(o.replay_capacity, o.per_alpha);
  limiter_ = std::make_unique<algorithms::RateLimiter>(
      algorithms::RateLimiterOptions{o.updates_per_step, o.warmup_steps, o.rate_slack});
  sample_rng_ = Rng(static_cast<uint64_t>(seed) * 7919 + 17);
  ROS_INFO(
      "learner: ~algorithm = %s (%s), ~env = %s, ~config = %s, ~seed = %d, ~checkpoint_dir = '%s', "
      "~checkpoint_every = %d policy versions, ~resume = %s, ~actor_timeout = %g s; %lld env "
      "steps, "
      "%g updates per step after %lld warm-up steps, batch %d, replay %lld (%.0f MB), policy "
      "published every %d updates%s",
      family.c_str(), off_policy_->name().c_str(), env_name_.c_str(),
      config_path.empty() ? "(built-in defaults)" : config_path.c_str(), seed,
      checkpoint_dir_.c_str(), checkpoint_every_, resume ? "true" : "false", actor_timeout_,
      static_cast<long long>(total_steps_), o.updates_per_step,
      static_cast<long long>(o.warmup_steps), o.batch_size,
      static_cast<long long>(o.replay_capacity), replay_->storage_bytes() / 1e6, o.publish_every,
      o.prioritized ? (", prioritized (alpha " + std::to_string(o.per_alpha) + ")").c_str() : "");
  if (resume) {
    try {
      load_off_policy(checkpoint_dir_);
      restore_train_stats(checkpoint_dir_, version_);
      ROS_INFO("learner: resumed from %s at %lu env steps, %lld updates", checkpoint_dir_.c_str(),
               static_cast<unsigned long>(env_steps_), static_cast<long long>(limiter_->updates()));
    } catch (const InputError& e) {
      fatal(std::string("~resume: ") + e.what());
    }
  }
}

PolicySnapshot LearnerNode::off_policy_snapshot() const {
  std::lock_guard<std::mutex> lock(algorithm_mutex_);
  PolicySnapshot s = off_policy_->snapshot(limiter_->steps());
  s.version = version_;
  s.warmup = limiter_->steps() < off_policy_->settings().warmup_steps;
  return s;
}

void LearnerNode::off_policy_join(const algorithms::StreamId& stream, const ActorStatus& status) {
  const Clock::time_point now = Clock::now();
  auto it = actors_.find(stream);
  if (it != actors_.end()) {
    it->second.heard = now;
    credits_.stepped(stream, static_cast<int64_t>(status.env_steps));
    return;
  }
  if (status.envs == 0 || status.chunk_steps == 0) {
    rejections_.reject("actor_status.envs", "actor " + std::to_string(status.actor_id) +
                                                " reports no env copies or chunk steps");
    return;
  }
  admit_actor(stream, static_cast<int>(status.envs), now);
  credits_.join(stream, static_cast<int64_t>(status.env_steps),
                static_cast<int64_t>(status.envs) * status.chunk_steps);
  ROS_INFO("learner: actor %u (epoch %lu, %u env copies, chunks of %u steps) joined; %zu live",
           stream.actor, static_cast<unsigned long>(stream.epoch), status.envs, status.chunk_steps,
           actors_.size());
  redistribute_credits();
}

void LearnerNode::redistribute_credits() {
  // Actors step whole chunks: the run ends at the first chunk boundary at or past total_steps.
  const int64_t allowance =
      std::min<int64_t>(limiter_->step_allowance(), total_steps_ + credits_.largest_quantum() - 1);
  if (credits_.distribute(allowance, limiter_->steps(), off_policy_->settings().rate_slack))
    publish_credits();
}

void LearnerNode::publish_credits() {
  StepCredits msg;
  msg.header.stamp = ros::Time::now();
  msg.learner_epoch = learner_epoch_;
  for (const auto& [stream, credit] : credits_.credits()) {
    msg.actor_ids.push_back(stream.actor);
    msg.actor_epochs.push_back(stream.epoch);
    msg.allowed_steps.push_back(static_cast<uint64_t>(credit));
  }
  credits_pub_.publish(msg);
}

void LearnerNode::take_off_policy_rollout(const algorithms::StreamId& stream,
                                          algorithms::StepChunk chunk) {
  try {
    algorithms::add_transitions(*replay_, chunk, off_policy_->settings().bootstrap_truncated,
                                priorities_.get());
  } catch (const InputError& e) {
    rejections_.reject("rollout.transitions", e.what());
    return;
  }
  const int64_t steps = static_cast<int64_t>(chunk.steps) * chunk.envs;
  limiter_->record_steps(steps);
  credits_.received(stream, steps);
  env_steps_ += static_cast<uint64_t>(steps);
  for (const envs::FinishedEpisode& e : chunk.finished) {
    report_returns_ += e.episode_return;
    ++report_episodes_;
  }
  auto it = actors_.find(stream);
  if (it != actors_.end()) it->second.progress = Clock::now();
  // The warm-up's end is news for the actors: they stop acting at random.
  if (limiter_->steps() >= off_policy_->settings().warmup_steps &&
      limiter_->steps() - steps < off_policy_->settings().warmup_steps) {
    ++version_;
    publish_policy();
  }
  redistribute_credits();
  data_arrived_.notify_all();
}

void LearnerNode::off_policy_loop() {
  const algorithms::OffPolicySettings settings = off_policy_->settings();
  algorithms::OffPolicyStats stats;
  long since_report = 0;
  double update_seconds = 0;
  Clock::time_point report_start = Clock::now();
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stop_updates_ && !failed_ && !done_) {
    if (!limiter_->can_update()) {
      if (static_cast<int64_t>(env_steps_) >= total_steps_) {
        // Every step is in and every update it allows is done: the run is complete. A model
        // evaluation still running finishes first, so the final checkpoint records its verdict.
        const auto join_evaluation = [&] {
          if (!eval_thread_.joinable()) return;
          lock.unlock();
          eval_thread_.join();
          lock.lock();
        };
        join_evaluation();
        // A run shorter than eval_every (or whose evaluations all came before selection began)
        // would end without a model: the final policy is evaluated for it.
        if (settings.eval_every > 0 && !std::isfinite(best_eval_mean_) &&
            static_cast<int64_t>(env_steps_) >= settings.best_from_steps) {
          ROS_INFO("learner: no evaluation kept a model: evaluating the final policy");
          start_evaluation();
          join_evaluation();
        }
        done_ = true;
        ++version_;
        publish_policy();
        publish_off_policy(stats, update_seconds, since_report);
        const double elapsed =
            std::chrono::duration<double>(Clock::now() - training_start_).count();
        ROS_INFO("learner: done after %lu env steps and %lld updates (%.1f s)",
                 static_cast<unsigned long>(env_steps_),
                 static_cast<long long>(limiter_->updates()), elapsed);
        if (!checkpoint_dir_.empty()) {
          save_in_background(checkpoint_dir_);
          lock.unlock();
          wait_for_checkpoints();
          lock.lock();
        }
        if (exit_when_done_) {
          exit_timer_ = nh_.createTimer(
              ros::Duration(2.0), [](const ros::TimerEvent&) { ros::requestShutdown(); }, true);
        }
        break;
      }
      data_arrived_.wait_for(lock, std::chrono::milliseconds(100));
      continue;
    }
    const int64_t steps = limiter_->steps();
    const uint64_t sampled_at = replay_->inserted();
    algorithms::TransitionBatch batch;
    nn::Matrix weights;
    if (priorities_) {
      batch =
          replay_->gather(priorities_->sample(settings.batch_size, replay_->size(), sample_rng_));
      const std::vector<float> w =
          priorities_->weights(batch.indices, off_policy_->per_beta(steps), replay_->size());
      weights = Eigen::Map<const nn::Matrix>(w.data(), static_cast<Eigen::Index>(w.size()), 1);
    } else {
      batch = replay_->sample(settings.batch_size, sample_rng_);
    }
    lock.unlock();
    const Clock::time_point start = Clock::now();
    {
      std::lock_guard<std::mutex> algorithm_lock(algorithm_mutex_);
      stats = off_policy_->update(batch, weights, steps);
    }
    update_seconds += std::chrono::duration<double>(Clock::now() - start).count();
    lock.lock();
    // Slots overwritten meanwhile got the max priority on insertion; the update's priorities
    // are about the old transitions, so those slots keep theirs.
    if (priorities_ && !stats.priorities.empty()) {
      std::vector<int64_t> slots;
      std::vector<double> values;
      const uint64_t written = replay_->inserted() - sampled_at;
      const auto capacity = static_cast<uint64_t>(replay_->capacity());
      for (size_t k = 0; k < batch.indices.size(); ++k) {
        // Insertion number n writes slot n % capacity.
        const uint64_t slot = static_cast<uint64_t>(batch.indices[k]);
        const uint64_t first = sampled_at % capacity;
        const bool overwritten =
            written >= capacity || (slot + capacity - first) % capacity < written;
        if (!overwritten) {
          slots.push_back(batch.indices[k]);
          values.push_back(stats.priorities[k]);
        }
      }
      priorities_->update(slots, values);
    }
    limiter_->record_update();
    redistribute_credits();
    if (settings.eval_every > 0 && !evaluating_ && limiter_->steps() >= next_eval_steps_ &&
        limiter_->steps() >= settings.warmup_steps) {
      next_eval_steps_ = (limiter_->steps() / settings.eval_every + 1) * settings.eval_every;
      start_evaluation();
    }
    if (++since_report >= settings.publish_every) {
      ++version_;
      publish_policy();
      publish_off_policy(stats, update_seconds, since_report);
      since_report = 0;
      update_seconds = 0;
      report_start = Clock::now();
      if (!checkpoint_dir_.empty() && version_ % static_cast<uint64_t>(checkpoint_every_) == 0) {
        // The copy (buffer included) under the lock; the files are written in the background.
        const auto checkpoint_start = Clock::now();
        save_in_background(checkpoint_dir_);
        checkpoint_seconds_ =
            std::chrono::duration<double>(Clock::now() - checkpoint_start).count();
        // Heartbeats waited for the lock meanwhile: not the actors' silence (a full 100k
        // SpaceInvaders replay took 3.3 s to copy beside another training, and its one actor
        // was taken as dead at every checkpoint).
        excuse_silence_since(checkpoint_start);
      }
    }
  }
}

void LearnerNode::start_evaluation() {
  if (eval_thread_.joinable()) eval_thread_.join();  // the last one is over (!evaluating_)
  evaluating_ = true;
  PolicySnapshot snapshot = off_policy_snapshot();
  const uint64_t steps = env_steps_;
  const algorithms::OffPolicySettings settings = off_policy_->settings();
  eval_thread_ = std::thread([this, snapshot, steps, settings] {
    std::vector<double> returns;
    try {
      returns = algorithms::evaluate_actor(env_name_, snapshot.policy.network,
                                           settings.eval_episodes, 1000003 + steps);
    } catch (const std::exception& e) {
      ROS_ERROR("learner: evaluation at %lu steps failed: %s", static_cast<unsigned long>(steps),
                e.what());
    }
    std::lock_guard<std::mutex> lock(mutex_);
    evaluating_ = false;
    if (returns.empty()) return;
    double mean = 0;
    for (double r : returns) mean += r;
    mean /= static_cast<double>(returns.size());
    const bool eligible = static_cast<int64_t>(steps) >= settings.best_from_steps;
    const bool best = eligible && mean > best_eval_mean_;
    // Selection starts where a robust run's eps reaches its target (a vanilla DQN's at 80% of
    // training, as the reference's).
    const std::string verdict =
        best ? " (best so far)"
             : (eligible ? ""
                         : " (before model selection starts at " +
                               std::to_string(settings.best_from_steps) + " steps: not kept)");
    ROS_INFO(
        "learner: evaluation of version %lu at %lu env steps: mean return %.1f over %zu "
        "episodes%s",
        static_cast<unsigned long>(snapshot.version), static_cast<unsigned long>(steps), mean,
        returns.size(), verdict.c_str());
    if (!best) return;
    best_eval_mean_ = mean;
    best_eval_version_ = snapshot.version;
    best_eval_steps_ = steps;
    if (checkpoint_dir_.empty()) return;
    const nlohmann::json state = {{"version", snapshot.version},
                                  {"iteration", snapshot.version},
                                  {"env_steps", steps},
                                  {"env", env_name_},
                                  {"algorithm", snapshot.algorithm},
                                  {"eval_mean", mean},
                                  {"eval_returns", returns}};
    submit_checkpoint(checkpoint_dir_ + "/best", [snapshot, state](const std::string& dir) {
      replace_directory_atomically(dir, [&](const std::string& staging) {
        nn::save_network_file(staging + "/policy.json", snapshot.policy);
        if (snapshot.value) {  // DDPG's critic; a DQN policy is its own Q network
          nn::NetworkFile value;
          value.network = *snapshot.value;
          nn::save_network_file(staging + "/value.json", value);
        }
        write_file_atomically(staging + "/state.json", state.dump(1) + "\n");
      });
    });
  });
}

void LearnerNode::publish_off_policy(const algorithms::OffPolicyStats& stats, double seconds,
                                     long updates) {
  const Clock::time_point now = Clock::now();
  const double window = std::chrono::duration<double>(now - iteration_start_).count();
  TrainStats s;
  s.header.stamp = ros::Time::now();
  s.iteration = version_;
  s.policy_version = version_;
  s.env_steps = env_steps_;
  s.steps_per_second = static_cast<double>(env_steps_ - report_steps_) / std::max(window, 1e-9);
  s.mean_return = report_episodes_ > 0 ? report_returns_ / report_episodes_ : std::nan("");
  s.episodes = report_episodes_;
  s.policy_loss = stats.actor_loss;
  s.value_loss = stats.critic_loss;
  s.update_seconds = seconds;
  s.sa_regularizer = stats.regularizer;
  s.sa_eps = stats.robust_eps;
  s.sa_seconds = stats.regularizer_seconds;
  s.actors = static_cast<uint32_t>(actors_.size());
  s.checkpoint_seconds = checkpoint_seconds_;
  {
    std::lock_guard<std::mutex> lock(checkpoint_mutex_);
    s.checkpoint_write_seconds = checkpoint_write_seconds_;
  }
  s.updates = static_cast<uint64_t>(limiter_->updates());
  s.update_ratio = limiter_->ratio();
  s.updates_per_second = static_cast<double>(updates) / std::max(window, 1e-9);
  s.replay_size = static_cast<uint64_t>(replay_->size());
  s.q_mean = stats.q_mean;
  stats_pub_.publish(s);
  record_train_stats(s);
  progress_rate_.add(window, static_cast<double>(env_steps_ - report_steps_));
  const double eta = progress_rate_.seconds_for(static_cast<double>(total_steps_) -
                                                static_cast<double>(env_steps_));
  ROS_INFO(
      "learner: version %lu, %lu/%lld env steps, %lld updates (ratio %.3f, %.0f/s), %.0f steps/s, "
      "mean return %.1f (%u episodes), critic loss %.4g%s, ETA %.0f s",
      static_cast<unsigned long>(version_), static_cast<unsigned long>(env_steps_),
      static_cast<long long>(total_steps_), static_cast<long long>(limiter_->updates()),
      s.update_ratio, s.updates_per_second, s.steps_per_second, s.mean_return, s.episodes,
      s.value_loss,
      stats.robust_eps > 0 ? (", SA regularizer " + std::to_string(stats.regularizer) + " at eps " +
                              std::to_string(stats.robust_eps))
                                 .c_str()
                           : "",
      eta);
  report_returns_ = 0;
  report_episodes_ = 0;
  report_steps_ = env_steps_;
  iteration_start_ = now;
}

LearnerNode::CheckpointJob LearnerNode::off_policy_checkpoint_job() const {
  // Copied here (the networks, the optimizer states, the buffer); written by the job.
  PolicySnapshot snapshot;
  std::vector<std::pair<std::string, nn::Network>> networks;
  nlohmann::json optimizer = nlohmann::json::object();
  std::shared_ptr<const algorithms::ReplayBuffer> replay;
  std::shared_ptr<const std::string> priorities;
  nlohmann::json state;
  {
    std::lock_guard<std::mutex> lock(algorithm_mutex_);
    snapshot = off_policy_->snapshot(limiter_->steps());
    for (const auto& [name, net] : off_policy_->networks()) networks.emplace_back(name, *net);
    for (const auto& [name, adam] : off_policy_->optimizers()) optimizer[name] = adam_json(*adam);
  }
  replay = std::make_shared<const algorithms::ReplayBuffer>(*replay_);
  if (priorities_) priorities = std::make_shared<const std::string>(priorities_->serialize());
  state = {{"version", version_},
           {"iteration", version_},
           {"env_steps", env_steps_},
           {"updates", limiter_->updates()},
           {"limiter_steps", limiter_->steps()},
           {"total_steps", total_steps_},
           {"best_eval_mean", std::isfinite(best_eval_mean_) ? nlohmann::json(best_eval_mean_)
                                                             : nlohmann::json(nullptr)},
           {"best_eval_version", best_eval_version_},
           {"best_eval_steps", best_eval_steps_},
           {"next_eval_steps", next_eval_steps_},
           {"env", env_name_},
           {"algorithm", off_policy_->name()}};
  const std::string curve = train_stats_csv_;
  return [snapshot, networks, optimizer, replay, priorities, state, curve](const std::string& dir) {
    replace_directory_atomically(dir, [&](const std::string& staging) {
      nn::save_network_file(staging + "/policy.json", snapshot.policy);
      for (const auto& [name, net] : networks) {
        if (name == "policy") continue;
        nn::NetworkFile f;
        f.network = net;
        nn::save_network_file(staging + "/" + name + ".json", f);
      }
      write_file_atomically(staging + "/optimizer.json", optimizer.dump() + "\n");
      write_file_atomically(staging + "/replay.bin", replay->serialize());
      if (priorities) write_file_atomically(staging + "/priorities.bin", *priorities);
      if (!curve.empty()) write_file_atomically(staging + "/train_stats.csv", curve);
      write_file_atomically(staging + "/state.json", state.dump(1) + "\n");
    });
  };
}

void LearnerNode::load_off_policy(const std::string& dir) {
  // Everything is read and checked before anything is changed: a bad checkpoint loses nothing.
  PinnedDirectory pinned(dir);
  auto file = [&](const std::string& name) {
    if (!pinned.exists(name)) throw InputError(dir + "/" + name + ": missing");
    return read_file(pinned.path(name));
  };
  nlohmann::json state, optimizer;
  try {
    state = nlohmann::json::parse(file("state.json"));
    optimizer = nlohmann::json::parse(file("optimizer.json"));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(dir + ": state.json or optimizer.json: " + e.what());
  }
  std::string algorithm;
  uint64_t version = 0, env_steps = 0;
  int64_t updates = 0, limiter_steps = 0;
  try {
    algorithm = state.at("algorithm").get<std::string>();
    version = state.at("version").get<uint64_t>();
    env_steps = state.at("env_steps").get<uint64_t>();
    updates = state.at("updates").get<int64_t>();
    limiter_steps = state.at("limiter_steps").get<int64_t>();
    if (state.at("env").get<std::string>() != env_name_)
      throw InputError(dir + ": a checkpoint of " + state.at("env").get<std::string>() + ", not " +
                       env_name_);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(dir + "/state.json: " + e.what());
  }
  if (algorithm != off_policy_->name())
    throw InputError(dir + ": a checkpoint of " + algorithm + ", this learner runs " +
                     off_policy_->name());
  std::map<std::string, nn::Network> networks;
  for (const auto& [name, net] : std::as_const(*off_policy_).networks()) {
    networks[name] =
        nn::parse_network_file(file(name + ".json"), dir + "/" + name + ".json").network;
  }
  algorithms::ReplayBuffer replay = algorithms::ReplayBuffer::deserialize(
      file("replay.bin"), observation_size_, action_size_, dir + "/replay.bin");
  if (replay.capacity() != replay_->capacity())
    throw InputError(dir + "/replay.bin: capacity " + std::to_string(replay.capacity()) +
                     ", the config's is " + std::to_string(replay_->capacity()));
  std::optional<algorithms::PrioritizedSampler> priorities;
  if (priorities_) {
    priorities = algorithms::PrioritizedSampler::deserialize(
        file("priorities.bin"), replay_->capacity(), dir + "/priorities.bin");
  }
  struct Moments {
    std::vector<float> m, v;
    long steps = 0;
  };
  std::vector<Moments> moments;
  std::lock_guard<std::mutex> lock(algorithm_mutex_);
  const auto optimizers = off_policy_->optimizers();
  for (const auto& [name, adam] : optimizers) {
    try {
      const nlohmann::json& j = optimizer.at(name);
      Moments m{j.at("m").get<std::vector<float>>(), j.at("v").get<std::vector<float>>(),
                j.at("steps").get<long>()};
      if (m.m.size() != adam->first_moment().size() || m.v.size() != m.m.size() || m.steps < 0)
        throw InputError(dir + "/optimizer.json: " + name + ": moments of the wrong size");
      moments.push_back(std::move(m));
    } catch (const nlohmann::json::exception& e) {
      throw InputError(dir + "/optimizer.json: " + name + ": " + e.what());
    }
  }
  off_policy_->restore(networks);  // checks the shapes before replacing anything
  for (size_t k = 0; k < optimizers.size(); ++k)
    optimizers[k].second->restore(moments[k].m, moments[k].v, moments[k].steps);
  *replay_ = std::move(replay);
  if (priorities) *priorities_ = std::move(*priorities);
  limiter_->restore(limiter_steps, updates);
  version_ = version;
  env_steps_ = env_steps;
  report_steps_ = env_steps;
  if (state.contains("best_eval_mean") && state["best_eval_mean"].is_number()) {
    best_eval_mean_ = state["best_eval_mean"].get<double>();
    best_eval_version_ = state.value("best_eval_version", uint64_t{0});
    best_eval_steps_ = state.value("best_eval_steps", uint64_t{0});
  }
  next_eval_steps_ = state.value("next_eval_steps", int64_t{0});
}

}  // namespace sa_rl::ros_bridge
