// The learner node's off-policy family (any OffPolicyTrainer: DDPG, SA-DDPG, DQN, SA-DQN): step
// credits, the update thread, reports and model selection. The replay, the rate limiter and the
// checkpoint's contents are the trainer's; the rest of the node (actor liveness, sequence checks,
// services, the checkpoint writer) is shared with the on-policy family (learner.cpp).

#include <cmath>
#include <nlohmann/json.hpp>

#include "sa_rl/algorithms/collectors.h"
#include "sa_rl/TrainStats.h"
#include "sa_rl/common/atomic_file.h"
#include "sa_rl/common/config.h"
#include "sa_rl/common/error.h"
#include "sa_rl/envs/env.h"
#include "sa_rl/ros/learner.h"
#include "sa_rl/ros/process.h"

namespace sa_rl::ros_bridge {

void LearnerNode::off_policy_join(const algorithms::StreamId& stream, const ActorStatus& status) {
  const Clock::time_point now = Clock::now();
  if (actors_.known(stream)) {
    actors_.heard(stream, now);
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
  const algorithms::RateLimiter& limiter = off_->limiter();
  const int64_t allowance = std::min<int64_t>(
      limiter.step_allowance(), off_->total_steps() + credits_.largest_quantum() - 1);
  if (credits_.distribute(allowance, limiter.steps(), off_->settings().rate_slack))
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
  bool warmup_over = false;
  try {
    warmup_over = off_->add(chunk);
  } catch (const InputError& e) {
    rejections_.reject("rollout.transitions", e.what());
    return;
  }
  const int64_t steps = static_cast<int64_t>(chunk.steps) * chunk.envs;
  credits_.received(stream, steps);
  for (const envs::FinishedEpisode& e : chunk.finished) {
    report_returns_ += e.episode_return;
    ++report_episodes_;
  }
  actors_.progressed(stream, Clock::now());
  // The warm-up's end is news for the actors: they stop acting at random.
  if (warmup_over) {
    off_->next_version();
    publish_policy();
  }
  redistribute_credits();
  data_arrived_.notify_all();
}

void LearnerNode::off_policy_loop() {
  const algorithms::OffPolicySettings settings = off_->settings();
  algorithms::OffPolicyStats stats;
  long since_report = 0;
  double update_seconds = 0;
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stop_updates_ && !failed_ && !done_) {
    if (!off_->can_update()) {
      if (off_->finished()) {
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
        if (settings.eval_every > 0 && !off_->selection().has_best() &&
            static_cast<int64_t>(progress().env_steps) >= settings.best_from_steps) {
          ROS_INFO("learner: no evaluation kept a model: evaluating the final policy");
          start_evaluation();
          join_evaluation();
        }
        done_ = true;
        off_->next_version();
        publish_policy();
        publish_off_policy(stats, update_seconds, since_report);
        const double elapsed =
            std::chrono::duration<double>(Clock::now() - training_start_).count();
        ROS_INFO("learner: done after %lu env steps and %lld updates (%.1f s)",
                 static_cast<unsigned long>(progress().env_steps),
                 static_cast<long long>(off_->limiter().updates()), elapsed);
        if (!checkpoint_dir_.empty()) {
          save_in_background(checkpoint_dir_);
          lock.unlock();
          checkpoints_.wait();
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
    const algorithms::ReplaySample sample = off_->sample();
    lock.unlock();
    const Clock::time_point start = Clock::now();
    stats = off_->learn(sample);
    update_seconds += std::chrono::duration<double>(Clock::now() - start).count();
    lock.lock();
    off_->finish(sample, stats);
    redistribute_credits();
    if (!evaluating_ && off_->evaluation_due()) start_evaluation();
    if (++since_report >= settings.publish_every) {
      off_->next_version();
      publish_policy();
      publish_off_policy(stats, update_seconds, since_report);
      since_report = 0;
      update_seconds = 0;
      const uint64_t version = progress().version;
      if (!checkpoint_dir_.empty() && version % static_cast<uint64_t>(checkpoint_every_) == 0) {
        // The copy (buffer included) under the lock; the files are written in the background.
        const auto checkpoint_start = Clock::now();
        save_in_background(checkpoint_dir_);
        checkpoint_seconds_ =
            std::chrono::duration<double>(Clock::now() - checkpoint_start).count();
        // Heartbeats waited for the lock meanwhile: not the actors' silence (a full 100k
        // SpaceInvaders replay took 3.3 s to copy beside another training, and its one actor
        // was taken as dead at every checkpoint).
        actors_.excuse_silence_since(checkpoint_start, Clock::now());
      }
    }
  }
}

void LearnerNode::start_evaluation() {
  if (eval_thread_.joinable()) eval_thread_.join();  // the last one is over (!evaluating_)
  evaluating_ = true;
  PolicySnapshot snapshot = trainer_->snapshot();
  const uint64_t steps = progress().env_steps;
  const algorithms::OffPolicySettings settings = off_->settings();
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
    algorithms::ModelSelection& selection = off_->selection();
    const bool best = eligible && mean > selection.best_mean;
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
    selection.best_mean = mean;
    selection.best_version = snapshot.version;
    selection.best_steps = steps;
    if (checkpoint_dir_.empty()) return;
    const nlohmann::json state = {{"version", snapshot.version},
                                  {"iteration", snapshot.version},
                                  {"env_steps", steps},
                                  {"env", env_name_},
                                  {"algorithm", snapshot.algorithm},
                                  {"policy_kind", algorithms::policy_kind_name(snapshot.kind)},
                                  {"eval_mean", mean},
                                  {"eval_returns", returns}};
    // The selected model: its policy (and critic) with its evaluation, in the checkpoint format.
    algorithms::TrainerState model;
    model.state = state;
    model.networks["policy"] = snapshot.policy;
    if (snapshot.value) model.networks["value"].network = *snapshot.value;  // DDPG's critic
    const std::string dir = checkpoint_dir_ + "/best";
    checkpoints_.submit(dir, [dir, model] { algorithms::write_trainer_state(dir, model); });
  });
}

void LearnerNode::publish_off_policy(const algorithms::OffPolicyStats& stats, double seconds,
                                     long updates) {
  const Clock::time_point now = Clock::now();
  const double window = std::chrono::duration<double>(now - iteration_start_).count();
  TrainStats s;
  s.header.stamp = ros::Time::now();
  const uint64_t env_steps = progress().env_steps;
  s.iteration = progress().version;
  s.policy_version = progress().version;
  s.env_steps = env_steps;
  s.steps_per_second = static_cast<double>(env_steps - report_steps_) / std::max(window, 1e-9);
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
  s.checkpoint_write_seconds = checkpoints_.last_seconds();
  s.updates = static_cast<uint64_t>(off_->limiter().updates());
  s.update_ratio = off_->limiter().ratio();
  s.updates_per_second = static_cast<double>(updates) / std::max(window, 1e-9);
  s.replay_size = static_cast<uint64_t>(off_->replay().size());
  s.q_mean = stats.q_mean;
  stats_pub_.publish(s);
  record_train_stats(s);
  progress_rate_.add(window, static_cast<double>(env_steps - report_steps_));
  const double eta = progress_rate_.seconds_for(static_cast<double>(off_->total_steps()) -
                                                static_cast<double>(env_steps));
  ROS_INFO(
      "learner: version %lu, %lu/%lld env steps, %lld updates (ratio %.3f, %.0f/s), %.0f steps/s, "
      "mean return %.1f (%u episodes), critic loss %.4g%s, ETA %.0f s",
      static_cast<unsigned long>(progress().version), static_cast<unsigned long>(env_steps),
      static_cast<long long>(off_->total_steps()),
      static_cast<long long>(off_->limiter().updates()),
      s.update_ratio, s.updates_per_second, s.steps_per_second, s.mean_return, s.episodes,
      s.value_loss,
      stats.robust_eps > 0 ? (", SA regularizer " + std::to_string(stats.regularizer) + " at eps " +
                              std::to_string(stats.robust_eps))
                                 .c_str()
                           : "",
      eta);
  report_returns_ = 0;
  report_episodes_ = 0;
  report_steps_ = env_steps;
  iteration_start_ = now;
}

}  // namespace sa_rl::ros_bridge
