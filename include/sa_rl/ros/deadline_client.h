#pragma once

// A service client whose calls have a deadline. roscpp's ServiceClient::call blocks until the
// server answers or the connection drops, so a hung server would block the caller forever: the
// call runs on a worker thread, and a call that misses its deadline is abandoned (its worker is
// detached and finishes on its own) and the next call gets a fresh worker and a fresh client.
// A failed call also renews the client, so a persistent connection to a server that restarted
// is re-established instead of failing forever.

#include <ros/ros.h>

#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace sa_rl::ros_bridge {

template <typename Service>
class DeadlineClient {
 public:
  DeadlineClient(ros::NodeHandle nh, std::string name, bool persistent)
      : nh_(std::move(nh)), name_(std::move(name)), persistent_(persistent) {}
  ~DeadlineClient() { retire(); }
  DeadlineClient(const DeadlineClient&) = delete;
  DeadlineClient& operator=(const DeadlineClient&) = delete;

  // Waits up to `timeout` seconds for the service to exist (if no client is connected yet).
  bool wait_for_service(double timeout) {
    return ros::service::waitForService(nh_.resolveName(name_), ros::Duration(timeout));
  }

  // Calls with a deadline of `timeout` seconds. False with `error` set if the call failed or
  // timed out (the service's own refusal, response.ok = false, is the caller's to read).
  bool call(Service& srv, double timeout, std::string* error) {
    if (!worker_) {
      worker_ = std::make_shared<Worker>(nh_, name_, persistent_);
      // The thread owns its worker too: an abandoned one outlives this client's reference.
      worker_->thread = std::thread([w = worker_] { w->run(); });
    }
    const std::shared_ptr<Worker> w = worker_;
    std::unique_lock<std::mutex> lock(w->mutex);
    std::swap(w->srv, srv);
    w->has_job = true;
    w->done = false;
    w->changed.notify_all();
    const bool finished =
        w->changed.wait_for(lock, std::chrono::duration<double>(timeout), [&] { return w->done; });
    if (!finished) {
      lock.unlock();
      if (error) *error = "no answer from " + name_ + " within " + std::to_string(timeout) + " s";
      retire();
      return false;
    }
    std::swap(w->srv, srv);
    w->done = false;
    const bool ok = w->ok;
    last_call_ = w->call_time;
    lock.unlock();
    if (!ok) {
      if (error) *error = "the call to " + name_ + " failed (is the service up?)";
      retire();
    }
    return ok;
  }

  // The time the last answered call spent inside roscpp's call (request written to answer
  // read); the rest of call()'s time is the hand-over to the worker thread and back.
  std::chrono::nanoseconds last_call_time() const { return last_call_; }

  // Drops the client: the next call connects anew.
  void retire() {
    if (!worker_) return;
    bool busy;
    {
      std::lock_guard<std::mutex> lock(worker_->mutex);
      worker_->stop = true;
      busy = worker_->busy;
      worker_->changed.notify_all();
    }
    // A worker inside a hung call cannot be joined; it exits when the call returns.
    if (busy)
      worker_->thread.detach();
    else
      worker_->thread.join();
    worker_.reset();
  }

 private:
  struct Worker {
    Worker(ros::NodeHandle& nh, const std::string& name, bool persistent)
        : client(nh.serviceClient<Service>(name, persistent)) {}
    void run() {
      std::unique_lock<std::mutex> lock(mutex);
      for (;;) {
        changed.wait(lock, [&] { return has_job || stop; });
        if (stop) return;
        Service local;
        std::swap(local, srv);
        has_job = false;
        busy = true;
        lock.unlock();
        const auto start = std::chrono::steady_clock::now();
        const bool result = client.call(local);
        const auto took = std::chrono::steady_clock::now() - start;
        lock.lock();
        call_time = std::chrono::duration_cast<std::chrono::nanoseconds>(took);
        busy = false;
        if (stop) return;  // abandoned: nobody waits for this answer
        std::swap(local, srv);
        ok = result;
        done = true;
        changed.notify_all();
      }
    }
    ros::ServiceClient client;
    std::mutex mutex;
    std::condition_variable changed;
    Service srv;
    bool has_job = false, done = false, ok = false, stop = false;
    bool busy = false;
    std::chrono::nanoseconds call_time{0};
    std::thread thread;
  };

  ros::NodeHandle nh_;
  std::string name_;
  bool persistent_;
  std::shared_ptr<Worker> worker_;
  std::chrono::nanoseconds last_call_{0};
};

}  // namespace sa_rl::ros_bridge
