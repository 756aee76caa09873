#pragma once

// A fixed set of worker threads running parallel loops. With one thread the loop runs inline.

#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace sa_rl {

class ThreadPool {
 public:
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int size() const { return static_cast<int>(workers_.size()) + 1; }
  // Calls f(i) for i in [0, n), split into contiguous blocks, one per thread (the caller runs
  // the first). Returns when all are done; rethrows the first exception thrown by f.
  void parallel_for(int n, const std::function<void(int)>& f);

 private:
  void worker(int index);
  void run_block(int block, int blocks);

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable start_, finished_;
  const std::function<void(int)>* task_ = nullptr;
  int n_ = 0;
  long generation_ = 0;
  int pending_ = 0;
  bool stop_ = false;
  std::exception_ptr error_;
};

}  // namespace sa_rl
