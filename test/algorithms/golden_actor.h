#pragma once

// The actor side of golden_runs.h for tests that drive the trainers (test_trainer.cpp) or the
// coordinators (test_learner_coordinator.cpp) as the actor node would, and the hash of the
// parameters a checkpoint holds.

#include <memory>
#include <optional>
#include <vector>

#include "golden_runs.h"
#include "sa_rl/algorithms/trainer.h"

namespace sa_rl::test {

using algorithms::OffPolicyTrainer;
using algorithms::OnPolicyTrainer;
using algorithms::Trainer;
using algorithms::TrainerState;

// The parameters a checkpoint holds, in the direct path's order (the agent's, then ATLA's
// adversary's; a policy's log std after its network).
inline uint64_t checkpoint_hash(const TrainerState& s) {
  ParameterHash h;
  std::vector<const TrainerState*> parts{&s};
  if (s.parts.count("adversary")) parts.push_back(&s.parts.at("adversary"));
  for (const TrainerState* part : parts) {
    for (const char* stem :
         {"policy", "value", "target_policy", "target_value", "worst_q", "worst_q_target"}) {
      const auto it = part->networks.find(stem);
      if (it == part->networks.end()) continue;
      h.add(it->second.network);
      if (it->second.recurrent) h.add(nn::recurrent_parameters(*it->second.recurrent));
      h.add(it->second.log_std);
    }
  }
  return h.value();
}

// The actor side of golden_runs.h, acting on the trainer's snapshots: one actor process (stream
// 1, epoch 77) whose chunks are numbered from 1.
class GoldenActor {
 public:
  explicit GoldenActor(const std::string& task)
      : task_(task),
        env_(task, 2, kGoldenSeed, 1),
        filter_(env_.observation_size(), 10.0),
        adversary_filter_(env_.observation_size(), 10.0),
        collector_(env_, filter_, 10.0),
        deterministic_(env_) {}

  // Until the trainer is done (or, with `stop_after`, that many iterations of this actor).
  void run_on_policy(OnPolicyTrainer& t, long stop_after = -1) {
    for (long k = 0; !t.done() && k != stop_after; ++k) {
      std::vector<algorithms::OnPolicyIteration::Segment> segments(1);
      segments[0].stream = {1, 77};
      segments[0].first_sequence = ++sequence_;
      segments[0].chunks.push_back(
          on_policy_chunk(t.snapshot(), t.steps_per_iteration(), t.progress().iteration));
      t.train(std::move(segments));
    }
  }

  // One iteration's steps (all of them, on the two env copies) of the version `s`, the
  // `iteration`th of the run.
  algorithms::StepChunk on_policy_chunk(const algorithms::PolicySnapshot& s,
                                        long steps_per_iteration, uint64_t iteration) {
    const algorithms::GaussianPolicy policy{s.policy.network, s.policy.log_std};
    const int steps = static_cast<int>(steps_per_iteration) / 2;
    algorithms::StepChunk chunk;
    if (algorithms::is_recurrent(s) && s.atla_role == "adversary") {
      // ATLA with LSTM policies: the LSTM adversary on the LSTM agent's adversary MDP.
      auto victim = std::make_shared<algorithms::PolicySnapshot>(s);
      victim->policy.observation_filter->set_frozen(true);
      envs::VectorEnv mdp(algorithms::adversary_factory(task_, victim, s.atla_eps, false), 2,
                          kGoldenSeed + iteration, 1);
      algorithms::RolloutCollector c(mdp, adversary_filter_, 10.0);
      chunk = c.collect_steps(
          algorithms::RecurrentGaussianPolicy{*s.atla_adversary->recurrent,
                                              s.atla_adversary->log_std},
          *s.atla_adversary_recurrent_value, steps, actor_rng_);
    } else if (algorithms::is_recurrent(s)) {
      // The collector carries the copies' LSTM states from one iteration to the next; in ATLA's
      // agent iterations an LSTM adversary perturbs what the agent sees.
      std::optional<algorithms::RecurrentGaussianPolicy> adversary;
      algorithms::Perturbation perturb;
      if (s.atla_role == "agent") {
        adversary.emplace(algorithms::RecurrentGaussianPolicy{*s.atla_adversary->recurrent,
                                                              s.atla_adversary->log_std});
        perturb = algorithms::sampled_recurrent_adversary_perturbation(
            *adversary, &*s.atla_adversary->observation_filter, s.atla_eps, 10.0f, perturb_rng_);
      }
      chunk = collector_.collect_steps(
          algorithms::RecurrentGaussianPolicy{*s.policy.recurrent, s.policy.log_std},
          *s.recurrent_value, steps, actor_rng_, perturb ? &perturb : nullptr);
    } else if (s.atla_role == "adversary") {
      auto victim = std::make_shared<algorithms::PolicySnapshot>(s);
      victim->policy.observation_filter->set_frozen(true);
      envs::VectorEnv mdp(
          algorithms::adversary_factory(task_, victim, s.atla_eps, false, s.atla_adversary_kind),
          2, kGoldenSeed + iteration, 1);
      algorithms::RolloutCollector c(mdp, adversary_filter_, 10.0);
      chunk = c.collect_steps({s.atla_adversary->network, s.atla_adversary->log_std},
                              *s.atla_adversary_value, steps, actor_rng_);
    } else if (s.atla_role == "agent") {
      const algorithms::GaussianPolicy adversary{s.atla_adversary->network,
                                                 s.atla_adversary->log_std};
      const algorithms::Perturbation perturb =
          s.atla_adversary_kind == algorithms::AdversaryKind::kPolicy
              ? algorithms::sampled_director_perturbation(
                    adversary, &*s.atla_adversary->observation_filter, s.policy.network,
                    s.atla_eps, 10.0f, perturb_rng_)
              : algorithms::sampled_adversary_perturbation(
                    adversary, &*s.atla_adversary->observation_filter, s.atla_eps, 10.0f,
                    perturb_rng_);
      chunk = collector_.collect_steps(policy, *s.value, steps, actor_rng_, &perturb);
    } else {
      chunk = collector_.collect_steps(policy, *s.value, steps, actor_rng_);
    }
    return chunk;
  }

  void run_off_policy(OffPolicyTrainer& t, int64_t stop_at_steps = -1) {
    while (t.limiter().steps() < t.total_steps() && t.limiter().steps() != stop_at_steps) {
      t.add(off_policy_chunk(t.snapshot()));
      while (t.can_update()) {
        const algorithms::ReplaySample sample = t.sample();
        t.finish(sample, t.learn(sample));
      }
    }
  }

  // 2 x 16 steps of the version `s`, as the actor node steps an off-policy policy.
  algorithms::StepChunk off_policy_chunk(const algorithms::PolicySnapshot& s) {
    if (s.adv_ratio > 0 && s.adv_eps > 0)
      deterministic_.set_adversarial_behaviour(s.adv_ratio, s.adv_eps, s.adv_steps);
    return deterministic_.collect_steps(s.policy.network,
                                        algorithms::is_q_policy(s) ? nullptr : &s.exploration,
                                        s.warmup, 16, actor_rng_, nullptr, s.epsilon);
  }

  void run(Trainer& t) {
    if (auto* on = dynamic_cast<OnPolicyTrainer*>(&t)) run_on_policy(*on);
    if (auto* off = dynamic_cast<OffPolicyTrainer*>(&t)) run_off_policy(*off);
  }

 private:
  std::string task_;
  envs::VectorEnv env_;
  nn::ObservationFilter filter_, adversary_filter_;
  algorithms::RolloutCollector collector_;
  algorithms::DeterministicCollector deterministic_;
  Rng actor_rng_{kGoldenSeed + 1}, perturb_rng_{kGoldenSeed + 2};
  uint64_t sequence_ = 0;
};

}  // namespace sa_rl::test
