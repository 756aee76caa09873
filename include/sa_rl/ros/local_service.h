#pragma once

// Services offered to callers in the same process. Nodelets in one manager (train.launch
// in_process:=true) share the process, yet roscpp serves every service call over loopback TCP:
// four thread hand-offs and ~170 us per call, more than the work of a step of 4 env copies. A
// server that also offers its handler here lets a caller in the same process call it directly,
// on the caller's thread: the same request and response types and the same handler, so the answer
// is the one TCP would bring. A direct call waits on no other process, so no deadline applies;
// a server in another process is not found here and is called over TCP as before.
//
// Offers are keyed by the service's resolved name (remappings applied by both sides' NodeHandle).
// Destroying an offer withdraws it and waits for direct calls under way.

#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <shared_mutex>
#include <string>
#include <typeinfo>

namespace sa_rl::ros_bridge {

namespace local_service_detail {

struct Entry {
  const std::type_info* type = nullptr;
  std::shared_ptr<void> handler;  // std::function<bool(Request&, Response&)> of `type`
  std::shared_mutex calls;        // shared by calls under way, exclusive to withdraw
  bool live = true;
};

void add(const std::string& name, const std::shared_ptr<Entry>& entry);
void remove(const std::string& name, const Entry* entry);
std::shared_ptr<Entry> find(const std::string& name);

}  // namespace local_service_detail

template <typename Service>
class LocalService {
 public:
  using Handler = std::function<bool(typename Service::Request&, typename Service::Response&)>;

  // Offers `handler` under `resolved_name` until this object is destroyed. A second offer of the
  // same name replaces the first (as a second roscpp server of one name would).
  LocalService(std::string resolved_name, Handler handler)
      : name_(std::move(resolved_name)), entry_(std::make_shared<local_service_detail::Entry>()) {
    entry_->type = &typeid(Service);
    entry_->handler = std::make_shared<Handler>(std::move(handler));
    local_service_detail::add(name_, entry_);
  }
  ~LocalService() {
    local_service_detail::remove(name_, entry_.get());
    std::unique_lock<std::shared_mutex> lock(entry_->calls);
    entry_->live = false;
  }
  LocalService(const LocalService&) = delete;
  LocalService& operator=(const LocalService&) = delete;

  // Calls the handler offered under `resolved_name` in this process: its result, or nullopt if
  // none is offered (or one of another service type), in which case the caller goes over TCP.
  static std::optional<bool> call(const std::string& resolved_name, Service& srv) {
    const std::shared_ptr<local_service_detail::Entry> entry =
        local_service_detail::find(resolved_name);
    if (!entry || *entry->type != typeid(Service)) return std::nullopt;
    std::shared_lock<std::shared_mutex> lock(entry->calls);
    if (!entry->live) return std::nullopt;
    return (*static_cast<Handler*>(entry->handler.get()))(srv.request, srv.response);
  }

 private:
  std::string name_;
  std::shared_ptr<local_service_detail::Entry> entry_;
};

}  // namespace sa_rl::ros_bridge
