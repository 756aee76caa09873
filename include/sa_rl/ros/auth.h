#pragma once

// The graph's authentication on the ROS side (docs/graph.md, "Authentication"). Every message and
// every service request and answer the nodes exchange ends with an sa_rl/Auth field. Its tag is
// common/auth.h's HMAC over the channel, the sender's name, epoch and counter and the message's
// serialization up to that field, so a changed field, a message moved to another topic or a
// replayed one is refused. An answer's tag also covers its request's, so an old answer cannot
// stand for a new call. Receivers check the tag before they use anything and count each refusal
// as "auth.<channel>.<why>" (why: unsigned, bad_tag, replayed, stale_epoch).
//
// Parameters (private, every node): ~auth (default true; false signs and checks nothing, and
// says so at start and on /diagnostics), ~auth_key_file (default "": the graph's own key under
// $ROS_HOME/sa_rl/keys/, named after the master's host and port, created owner-only on first
// use; a path given must exist, so that a host does not make up a key of its own).

#include <diagnostic_updater/DiagnosticStatusWrapper.h>
#include <ros/ros.h>
#include <ros/serialization.h>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "sa_rl/common/auth.h"
#include "sa_rl/ros/rejections.h"

namespace sa_rl::ros_bridge {

// The default key file of the graph whose master is `master_uri` under `ros_home`:
// <ros_home>/sa_rl/keys/<host>_<port>.key.
std::string default_auth_key_path(const std::string& master_uri, const std::string& ros_home);

class GraphAuth {
 public:
  // Off: signs and checks nothing.
  GraphAuth() = default;
  // On, with `key` (tests, and tools that hold a key).
  GraphAuth(const auth::Key& key, const std::string& sender);
  // From ~auth and ~auth_key_file of `pnh` (logged); the sender is pnh's namespace, the node's
  // name. InputError naming the parameter on a bad key or file.
  static GraphAuth from_params(ros::NodeHandle& pnh);

  bool enabled() const { return signer_ != nullptr; }
  const std::string& key_file() const { return key_file_; }
  // "auth" on /diagnostics: "on", or "OFF" with the status raised to WARN.
  void report(diagnostic_updater::DiagnosticStatusWrapper& status) const;

  // Signs `msg` for `channel` (a topic's or service's resolved name).
  template <class M>
  void sign(M& msg, const std::string& channel) const {
    if (!enabled()) return;
    const Payload p = payload(msg);
    fill(msg.auth, signer_->sign(channel, p.data(), p.size()));
  }
  // True if `msg` may be used: auth is off, or its tag is right for `channel` and it is no
  // replay. Otherwise counts the refusal in `rejections`.
  template <class M>
  bool check(const M& msg, const std::string& channel, RejectionCounter& rejections) const {
    if (!enabled()) return true;
    std::string why;
    if (const std::optional<auth::Stamp> stamp = stamp_of(msg.auth, &why)) {
      const Payload p = payload(msg);
      const auth::Verifier::Verdict v = verifier_->verify(channel, *stamp, p.data(), p.size());
      if (v == auth::Verifier::Verdict::kAccepted) return true;
      why = auth::Verifier::verdict_name(v);
    }
    rejections.reject("auth." + channel_kind(channel) + "." + why,
                      "a message on " + channel + " from '" + msg.auth.sender + "': " + why);
    return false;
  }

  // Services: the request is signed and checked as a message on "<service>/request"; the answer
  // on "<service>/response" bound to its request's tag.
  template <class Req>
  void sign_request(Req& req, const std::string& service) const {
    sign(req, service + "/request");
  }
  template <class Req>
  bool check_request(const Req& req, const std::string& service,
                     RejectionCounter& rejections) const {
    return check(req, service + "/request", rejections);
  }
  template <class Res, class Req>
  void sign_response(Res& res, const Req& req, const std::string& service) const {
    if (!enabled()) return;
    const Payload p = payload(res);
    fill(res.auth, signer_->sign(response_channel(service, req.auth.tag), p.data(), p.size()));
  }
  // A service handler's frame: `answer()` runs only for a request signed for `service`; any
  // other is answered ok = false, "refused: ...", and nothing is done. The answer is signed on
  // every path. True: the call itself went through, its answer carries any error.
  template <class Req, class Res, class Answer>
  bool serve(const Req& req, Res& res, const std::string& service, RejectionCounter& rejections,
             Answer&& answer) const {
    if (check_request(req, service, rejections)) {
      answer();
    } else {
      res.ok = false;
      res.error = "refused: the request to " + service +
                  " is not signed with the graph's key (docs/graph.md, \"Authentication\")";
    }
    sign_response(res, req, service);
    return true;
  }
  // False with `why` set if the answer's tag is not right for the request that had
  // `request_tag` (its auth.tag as sent).
  template <class Res>
  bool check_response(const Res& res, const std::vector<uint8_t>& request_tag,
                      const std::string& service, std::string* why) const {
    if (!enabled()) return true;
    std::string reason;
    const std::optional<auth::Stamp> stamp = stamp_of(res.auth, &reason);
    const Payload p = payload(res);
    if (stamp && auth::tag_matches(*key_, response_channel(service, request_tag), *stamp,
                                   p.data(), p.size()))
      return true;
    if (why) *why = "the answer of " + service + " is " + (stamp ? "not signed for this call" : reason);
    return false;
  }

 private:
  // A message's serialization up to its Auth field (the last), its header's seq zeroed. The
  // bytes live in a buffer of the calling thread, reused by its next payload (no allocation per
  // message once the buffer has grown): a Payload is used before the next one is made.
  class Payload {
   public:
    Payload(const uint8_t* data, size_t size) : data_(data), size_(size) {}
    const uint8_t* data() const { return data_; }
    size_t size() const { return size_; }

   private:
    const uint8_t* data_;
    size_t size_;
  };
  template <class M>
  static Payload payload(const M& msg) {
    namespace ser = ros::serialization;
    thread_local std::vector<uint8_t> bytes;
    const uint32_t length = ser::serializationLength(msg);
    if (bytes.size() < length) bytes.resize(length);
    ser::OStream stream(bytes.data(), length);
    ser::serialize(stream, msg);
    // roscpp's publisher writes its own sequence number into a header (the first field, when
    // there is one) after the message was signed: the header's seq is left out of the tag.
    if (ros::message_traits::hasHeader<M>() && length >= 4) std::fill_n(bytes.begin(), 4, 0);
    return Payload(bytes.data(), length - ser::serializationLength(msg.auth));
  }
  template <class A>
  static void fill(A& field, const auth::Stamp& s) {
    field.sender = s.sender;
    field.epoch = s.epoch;
    field.counter = s.counter;
    field.tag.assign(s.tag.begin(), s.tag.end());
  }
  template <class A>
  static std::optional<auth::Stamp> stamp_of(const A& field, std::string* why) {
    if (field.tag.empty()) {
      *why = "unsigned";
      return std::nullopt;
    }
    if (field.tag.size() != auth::Digest().size()) {
      *why = "bad_tag";
      return std::nullopt;
    }
    auth::Stamp s;
    s.sender = field.sender;
    s.epoch = field.epoch;
    s.counter = field.counter;
    std::copy(field.tag.begin(), field.tag.end(), s.tag.begin());
    return s;
  }
  static std::string response_channel(const std::string& service, const std::vector<uint8_t>& tag);
  // "rollouts" for "/ns/rollouts", "perturb.request" for "/perturb/request".
  static std::string channel_kind(const std::string& channel);

  std::shared_ptr<auth::Key> key_;
  std::shared_ptr<auth::Signer> signer_;
  std::shared_ptr<auth::Verifier> verifier_;
  std::string key_file_;
};

}  // namespace sa_rl::ros_bridge
