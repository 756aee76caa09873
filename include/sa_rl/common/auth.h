#pragma once

// Message authentication for a graph (the first part of issue 42): a key per graph, and
// HMAC-SHA256 tags (OpenSSL's) over what a node sends, covering the message's kind (its topic or
// service), the sender's id, its process epoch and a per-sender counter, so that a forged message
// fails the tag and a replayed genuine one fails the counter. The tag is compared in constant
// time. What a message's payload is (its serialized bytes without the tag) is the caller's. No
// ROS.

#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <utility>

namespace sa_rl::auth {

using Digest = std::array<uint8_t, 32>;

// HMAC-SHA256 of `data` under `key` (OpenSSL's HMAC).
Digest hmac_sha256(const uint8_t* key, size_t key_size, const uint8_t* data, size_t size);

// A graph's key: 32 random bytes (OpenSSL's RAND_bytes), kept in a file that only its owner may
// read or write (mode 0600), hex-encoded on one line.
class Key {
 public:
  // InputError naming the file: missing, readable or writable by group or others, or not 64 hex
  // digits.
  static Key load(const std::string& path);
  // A new key written with mode 0600 and linked into place (its directory created 0700 if
  // absent); InputError if the file exists (a key is never overwritten). A process that loses a
  // race to create the same file loads the winner's.
  static Key create(const std::string& path);
  // load() if the file exists, else create().
  static Key load_or_create(const std::string& path);
  static Key from_bytes(const Digest& bytes) { return Key(bytes); }

  const Digest& bytes() const { return bytes_; }

 private:
  explicit Key(const Digest& bytes) : bytes_(bytes) {}
  Digest bytes_{};
};

// Who sent a message, and its place in the sender's sequence.
struct Stamp {
  std::string sender;   // the node's id (its name)
  uint64_t epoch = 0;   // the sender's process epoch (a restart is a new epoch)
  uint64_t counter = 0;  // 1, 2, ... per (sender, epoch)
  Digest tag{};
};

// The tag of a message of `kind` with `payload` as `stamp` says (its tag ignored): the fields are
// length-prefixed, so no two different messages encode alike.
Digest tag_of(const Key& key, const std::string& kind, const Stamp& stamp, const uint8_t* payload,
              size_t size);

// Signs a node's messages: one counter for all its kinds. Thread-safe.
class Signer {
 public:
  Signer(Key key, std::string sender, uint64_t epoch)
      : key_(key), sender_(std::move(sender)), epoch_(epoch) {}
  Stamp sign(const std::string& kind, const uint8_t* payload, size_t size);

 private:
  Key key_;
  std::string sender_;
  uint64_t epoch_;
  std::mutex mutex_;
  uint64_t counter_ = 0;
};

// Whether `stamp.tag` is the tag of that message (compared in constant time); no replay check.
bool tag_matches(const Key& key, const std::string& kind, const Stamp& stamp,
                 const uint8_t* payload, size_t size);

// Checks the messages a node receives. Per (kind, sender) it keeps the newest epoch, the highest
// counter accepted in it and which of the kWindow counters below that it has accepted (IPsec's
// anti-replay window, RFC 4303 3.4.3): a counter seen before, or older than the window, is a
// replay, and an epoch older than the newest is a replay of a process that has since restarted
// (epochs are start times). The window lets concurrent calls of one sender, on connections of
// their own, arrive out of order. Messages of several kinds from one sender share its counter,
// so the receiver keeps one per kind. Only messages with a valid tag are kept, so a forger
// cannot grow the table. Thread-safe.
class Verifier {
 public:
  explicit Verifier(Key key) : key_(key) {}
  enum class Verdict { kAccepted, kBadTag, kReplayed, kStaleEpoch };
  Verdict verify(const std::string& kind, const Stamp& stamp, const uint8_t* payload, size_t size);
  // "accepted", "bad_tag", "replayed", "stale_epoch"
  static const char* verdict_name(Verdict v);

  static constexpr uint64_t kWindow = 64;

 private:
  struct Newest {
    uint64_t epoch = 0, counter = 0;
    uint64_t seen = 0;  // bit k: counter - k was accepted
  };
  Key key_;
  std::mutex mutex_;
  std::map<std::pair<std::string, std::string>, Newest> newest_;
};

}  // namespace sa_rl::auth
