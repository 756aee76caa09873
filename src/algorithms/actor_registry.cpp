#include "sa_rl/algorithms/actor_registry.h"

#include <algorithm>

#include "sa_rl/common/error.h"

namespace sa_rl::algorithms {
namespace {

double seconds_between(ActorRegistry::Time from, ActorRegistry::Time to) {
  return std::chrono::duration<double>(to - from).count();
}

}  // namespace

ActorRegistry::ActorRegistry(double actor_timeout, double stall_timeout)
    : actor_timeout_(actor_timeout), stall_timeout_(stall_timeout) {
  if (!(actor_timeout > 0)) throw InputError("~actor_timeout: expected a number of seconds > 0");
  if (!(stall_timeout > 0)) throw InputError("~stall_timeout: expected a number of seconds > 0");
}

void ActorRegistry::heard(const StreamId& stream, Time now) {
  const auto it = actors_.find(stream);
  if (it != actors_.end()) it->second.heard = now;
}

std::vector<StreamId> ActorRegistry::predecessors(const StreamId& stream) const {
  std::vector<StreamId> out;
  for (const auto& [s, record] : actors_)
    if (s.actor == stream.actor && s != stream) out.push_back(s);
  return out;
}

void ActorRegistry::admit(const StreamId& stream, int envs, Time now) {
  actors_[stream] = {envs, now, now};
}

void ActorRegistry::progressed(const StreamId& stream, Time now) {
  const auto it = actors_.find(stream);
  if (it != actors_.end()) it->second.progress = now;
}

void ActorRegistry::all_progressed(Time now) {
  for (auto& [stream, record] : actors_) record.progress = now;
}

std::vector<std::pair<StreamId, double>> ActorRegistry::dead(Time now) const {
  std::vector<std::pair<StreamId, double>> out;
  for (const auto& [stream, record] : actors_) {
    const double silent = seconds_between(record.heard, now);
    if (silent > actor_timeout_) out.emplace_back(stream, silent);
  }
  return out;
}

std::vector<std::pair<StreamId, double>> ActorRegistry::stalled(const std::vector<StreamId>& owing,
                                                                Time now) const {
  std::vector<std::pair<StreamId, double>> out;
  for (const StreamId& stream : owing) {
    const auto it = actors_.find(stream);
    if (it == actors_.end()) continue;
    const double idle = seconds_between(it->second.progress, now);
    if (idle > stall_timeout_) out.emplace_back(stream, idle);
  }
  return out;
}

void ActorRegistry::excuse_silence_since(Time deaf_from, Time now) {
  const Clock::duration deaf = now - deaf_from;
  for (auto& [stream, record] : actors_) {
    if (record.heard <= deaf_from) record.heard = std::min(now, record.heard + deaf);
  }
}

LiveActors ActorRegistry::live(const StreamId* except) const {
  LiveActors out;
  for (const auto& [stream, record] : actors_) {
    if (except == nullptr || stream != *except) out[stream] = record.envs;
  }
  return out;
}

}  // namespace sa_rl::algorithms
