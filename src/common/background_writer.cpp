#include "sa_rl/common/background_writer.h"

#include <chrono>
#include <exception>

namespace sa_rl {

BackgroundWriter::BackgroundWriter(
    std::function<void(const std::string&, const std::string&)> on_error)
    : on_error_(std::move(on_error)), thread_([this] { run(); }) {}

BackgroundWriter::~BackgroundWriter() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;  // the pending job, if any, still runs
    changed_.notify_all();
  }
  thread_.join();
}

void BackgroundWriter::submit(std::string what, std::function<void()> job) {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [&] { return !pending_ && !writing_; });
  pending_.emplace(std::move(what), std::move(job));
  changed_.notify_all();
}

void BackgroundWriter::wait() {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [&] { return !pending_ && !writing_; });
}

double BackgroundWriter::last_seconds() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return last_seconds_;
}

void BackgroundWriter::run() {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    changed_.wait(lock, [&] { return pending_ || stopping_; });
    if (!pending_) return;  // stopping, nothing left to write
    auto [what, job] = std::move(*pending_);
    pending_.reset();
    writing_ = true;
    lock.unlock();
    const auto start = std::chrono::steady_clock::now();
    try {
      job();
    } catch (const std::exception& e) {
      on_error_(what, e.what());
    }
    lock.lock();
    last_seconds_ =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    writing_ = false;
    changed_.notify_all();
  }
}

}  // namespace sa_rl
