#pragma once

// The learner's bookkeeping of one on-policy iteration over actors that come and go: it grants
// the iteration's steps to the live actors, accepts each actor process's chunks up to its grant,
// shrinks the grant of an actor that died or stalled to what it delivered and grants the rest
// to the others, and hands back the chunks as segments of consecutive steps for GAE. The sum
// of the grants is always exactly steps_per_iteration, so the update sees exactly that many
// steps of the current version.

#include <cstdint>
#include <map>
#include <set>
#include <tuple>
#include <vector>

#include "sa_rl/algorithms/actor_stream.h"
#include "sa_rl/algorithms/ppo.h"

namespace sa_rl::algorithms {

struct Grant {
  uint32_t id = 0;  // per version, from 1
  StreamId stream;
  long steps = 0;
};

// The live actors the learner may grant steps to, with their env copies (a grant is a multiple).
using LiveActors = std::map<StreamId, int>;

// Splits `steps` over `live` as evenly as possible in multiples of each actor's envs. Empty if
// `live` is empty or the steps cannot be expressed in those multiples.
std::vector<std::pair<StreamId, long>> split_steps(long steps, const LiveActors& live);

// Remembers the highest chunk sequence number of every stream: a chunk at or below it is a
// duplicate or a replay (TCP keeps one stream's chunks in order).
class SequenceTracker {
 public:
  // True if `sequence` is new for `stream` (and records it).
  bool accept(const StreamId& stream, uint64_t sequence);
  void forget(const StreamId& stream) { highest_.erase(stream); }
  size_t streams() const { return highest_.size(); }

 private:
  std::map<StreamId, uint64_t> highest_;
};

class OnPolicyIteration {
 public:
  explicit OnPolicyIteration(long steps_per_iteration = 0) : steps_(steps_per_iteration) {}

  // A new version: forgets every chunk and grant, grants all steps to `live` (possibly none).
  void begin(const LiveActors& live);

  // kTruncated: the chunk crossed the stream's grant (which shrank while the chunk was on its
  // way: a rebalance); its first steps up to the grant are taken, the rest refused. Refusing it
  // whole would leave the stream owing steps its actor believes it sent, until a stall.
  enum class Verdict { kAccepted, kTruncated, kNoGrant, kOverGrant };
  // A chunk of the current version (the caller checked version, sizes and sequence novelty).
  // `refused_steps`, if given, gets the steps not taken.
  Verdict add(const StreamId& stream, uint64_t sequence, StepChunk chunk,
              long* refused_steps = nullptr);

  // `stream` will deliver nothing more for this version: its grants shrink to what it delivered
  // and the remainder goes to `live` (which should not contain it). True if grants changed.
  bool revoke(const StreamId& stream, const LiveActors& live);
  // Grants what no grant covers (after revocations while nobody else was live) to `live`.
  bool grant_unassigned(const LiveActors& live);
  // An actor joined: the steps still to come are split over `live` again (each stream keeps
  // what it delivered). Grants keep their ids and only shrink (new ones cover the rest), so an
  // actor already collecting stops at its new share; a chunk it had on the way beyond that is
  // taken up to its grant (kTruncated), never counted twice. True if grants changed.
  bool rebalance(const LiveActors& live);

  bool complete() const { return steps_ > 0 && received_ == steps_; }
  long steps_per_iteration() const { return steps_; }
  long received() const { return received_; }
  long received(const StreamId& stream) const;
  long granted(const StreamId& stream) const;
  long unassigned() const;
  const std::vector<Grant>& grants() const { return grants_; }
  std::vector<StreamId> streams_owing() const;  // granted more than received so far

  struct Segment {
    StreamId stream;
    uint64_t first_sequence = 0;
    std::vector<StepChunk> chunks;  // consecutive sequence numbers from first_sequence
  };
  // The chunks as segments of consecutive sequence numbers, in (stream, sequence) order: a gap
  // (a lost chunk) or a truncated chunk ends a segment, which GAE then bootstraps from its last
  // chunk's last_values.
  // Moves the chunks out: call once, when complete().
  std::vector<Segment> take_segments();

 private:
  void grant(const std::vector<std::pair<StreamId, long>>& shares);

  long steps_ = 0, received_ = 0;
  uint32_t next_grant_ = 1;
  std::vector<Grant> grants_;
  std::map<StreamId, long> allowance_, delivered_;
  std::map<StreamId, std::map<uint64_t, StepChunk>> chunks_;
  std::map<StreamId, std::set<uint64_t>> cut_after_;  // truncated chunks: a segment ends there
};

}  // namespace sa_rl::algorithms
