// The learner's checkpoint writer without a master: jobs run one at a time in order, submit
// waits for the previous one, a failing job is reported and the next still runs, and the
// destructor finishes a pending job.

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "sa_rl/common/background_writer.h"

namespace sa_rl {
namespace {

TEST(BackgroundWriter, JobsRunInOrderOneAtATimeAndFailuresAreReported) {
  std::vector<std::string> errors;
  std::vector<int> order;
  std::atomic<int> running{0}, most{0};
  {
    BackgroundWriter w([&](const std::string& what, const std::string& message) {
      errors.push_back(what + ": " + message);
    });
    for (int k = 0; k < 5; ++k) {
      w.submit("job " + std::to_string(k), [&, k] {
        most = std::max(most.load(), ++running);
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
        order.push_back(k);
        --running;
        if (k == 2) throw std::runtime_error("disk full");
      });
    }
    w.wait();
    EXPECT_EQ(order, (std::vector<int>{0, 1, 2, 3, 4}));
    EXPECT_GT(w.last_seconds(), 0.0);
    // The destructor runs the last submitted job before it returns.
    w.submit("last", [&] {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      order.push_back(5);
    });
  }
  EXPECT_EQ(order.size(), 6u);
  EXPECT_EQ(most.load(), 1);
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0], "job 2: disk full");
}

}  // namespace
}  // namespace sa_rl
