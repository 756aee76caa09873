#pragma once

// Writes on a thread of its own, one job at a time (the learner's checkpoints: the state is
// copied on the training thread, the files written here). submit() waits for the previous job,
// so at most one write is behind; the destructor finishes a pending job before it returns.

#include <condition_variable>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>

namespace sa_rl {

class BackgroundWriter {
 public:
  // `on_error(what, message)`: a job threw (`what` is the label it was submitted with).
  explicit BackgroundWriter(std::function<void(const std::string&, const std::string&)> on_error);
  ~BackgroundWriter();
  BackgroundWriter(const BackgroundWriter&) = delete;
  BackgroundWriter& operator=(const BackgroundWriter&) = delete;

  // Once the previous job is written: `job` runs on the writer's thread.
  void submit(std::string what, std::function<void()> job);
  // Until nothing is pending or being written.
  void wait();
  // Wall seconds of the last job (0 before the first).
  double last_seconds() const;

 private:
  void run();

  std::function<void(const std::string&, const std::string&)> on_error_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::optional<std::pair<std::string, std::function<void()>>> pending_;
  bool writing_ = false, stopping_ = false;
  double last_seconds_ = 0;
  std::thread thread_;  // last: started once the rest exists
};

}  // namespace sa_rl
