#include "sa_rl/common/thread_pool.h"

#include <chrono>
#include <stdexcept>

namespace sa_rl {
namespace {

// Waking a sleeping thread costs tens of microseconds on this kind of (virtual) machine, as much
// as stepping an env; so both sides spin this long before they block.
constexpr auto kSpin = std::chrono::microseconds(200);

template <typename Done>
bool spin_until(Done done) {
  const auto until = std::chrono::steady_clock::now() + kSpin;
  while (!done()) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::yield();
  }
  return true;
}

}  // namespace

ThreadPool::ThreadPool(int threads) {
  if (threads < 1) throw std::invalid_argument("thread pool: need at least one thread");
  for (int i = 1; i < threads; ++i) workers_.emplace_back([this] { worker(); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  start_.notify_all();
  for (std::thread& t : workers_) t.join();
}

void ThreadPool::run_items() {
  // Items are claimed one at a time, so uneven items (an env that resets) do not leave a thread
  // idle while another finishes a fixed block.
  for (;;) {
    const int i = next_.fetch_add(1);
    if (i >= n_) return;
    try {
      (*task_)(i);
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!error_) error_ = std::current_exception();
    }
  }
}

void ThreadPool::worker() {
  long seen = 0;
  for (;;) {
    if (!spin_until([&] { return generation_.load() != seen || stop_.load(); })) {
      std::unique_lock<std::mutex> lock(mutex_);
      start_.wait(lock, [&] { return stop_.load() || generation_.load() != seen; });
    }
    if (stop_.load()) return;
    seen = generation_.load();
    run_items();
    if (pending_.fetch_sub(1) == 1) {
      std::lock_guard<std::mutex> lock(mutex_);
      finished_.notify_one();
    }
  }
}

void ThreadPool::parallel_for(int n, const std::function<void(int)>& f) {
  if (workers_.empty() || n <= 1) {
    for (int i = 0; i < n; ++i) f(i);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    task_ = &f;
    n_ = n;
    error_ = nullptr;
    next_.store(0);
    pending_.store(static_cast<int>(workers_.size()));
    generation_.fetch_add(1);  // publishes the fields above to spinning workers
  }
  start_.notify_all();
  run_items();
  if (!spin_until([&] { return pending_.load() == 0; })) {
    std::unique_lock<std::mutex> lock(mutex_);
    finished_.wait(lock, [&] { return pending_.load() == 0; });
  }
  std::exception_ptr error;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    error = error_;
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace sa_rl
