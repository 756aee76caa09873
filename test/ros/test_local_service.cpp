// Same-process service calls (ros/local_service.h): found by resolved name and type, withdrawn
// with their offer, and an offer's end waits for the calls under way.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <future>
#include <thread>

#include "sa_rl/Perturb.h"
#include "sa_rl/ros/local_service.h"

namespace sa_rl::ros_bridge {
namespace {

// A second service type, to check that an offer is only found with its own.
struct Echo {
  struct Request {
    int x = 0;
  } request;
  struct Response {
    int y = 0;
  } response;
};

TEST(LocalService, ACallReachesTheHandlerOfferedUnderItsName) {
  LocalService<Perturb> offer("/ns/perturb", [](Perturb::Request& req, Perturb::Response& res) {
    res.ok = true;
    res.observations.assign(req.observations.size(), 2.0f);
    res.error = req.attack;
    return true;
  });
  Perturb srv;
  srv.request.attack = "mad";
  srv.request.observations = {1.0f, 3.0f};
  const std::optional<bool> result = LocalService<Perturb>::call("/ns/perturb", srv);
  ASSERT_TRUE(result);
  EXPECT_TRUE(*result);
  EXPECT_TRUE(srv.response.ok);
  EXPECT_EQ(srv.response.error, "mad");
  EXPECT_EQ(srv.response.observations, std::vector<float>({2.0f, 2.0f}));
  // The handler's own false (roscpp: the call failed) comes back as it is.
  LocalService<Perturb> failing("/failing",
                                [](Perturb::Request&, Perturb::Response&) { return false; });
  EXPECT_EQ(LocalService<Perturb>::call("/failing", srv), std::optional<bool>(false));
}

TEST(LocalService, OtherNamesOtherTypesAndWithdrawnOffersAreNotFound) {
  Perturb srv;
  EXPECT_FALSE(LocalService<Perturb>::call("/perturb", srv));
  {
    LocalService<Perturb> offer("/perturb",
                                [](Perturb::Request&, Perturb::Response&) { return true; });
    EXPECT_TRUE(LocalService<Perturb>::call("/perturb", srv));
    EXPECT_FALSE(LocalService<Perturb>::call("/other/perturb", srv));
    Echo echo;
    EXPECT_FALSE(LocalService<Echo>::call("/perturb", echo));
  }
  EXPECT_FALSE(LocalService<Perturb>::call("/perturb", srv));
}

TEST(LocalService, ASecondOfferReplacesTheFirstAndOutlivesIt) {
  auto first = std::make_unique<LocalService<Echo>>(
      "/echo", [](Echo::Request&, Echo::Response& res) { return (res.y = 1), true; });
  LocalService<Echo> second("/echo",
                            [](Echo::Request&, Echo::Response& res) { return (res.y = 2), true; });
  Echo e;
  ASSERT_TRUE(LocalService<Echo>::call("/echo", e));
  EXPECT_EQ(e.response.y, 2);
  first.reset();  // withdrawing the replaced offer leaves the newer one in place
  e.response.y = 0;
  ASSERT_TRUE(LocalService<Echo>::call("/echo", e));
  EXPECT_EQ(e.response.y, 2);
}

TEST(LocalService, WithdrawingWaitsForTheCallsUnderWay) {
  std::atomic<bool> entered{false}, finished{false};
  std::promise<void> release;
  std::shared_future<void> released = release.get_future().share();
  auto offer = std::make_unique<LocalService<Echo>>("/slow", [&](Echo::Request&, Echo::Response&) {
    entered = true;
    released.wait();
    finished = true;
    return true;
  });
  std::thread caller([] {
    Echo e;
    LocalService<Echo>::call("/slow", e);
  });
  while (!entered) std::this_thread::yield();
  std::atomic<bool> withdrawn{false};
  std::thread withdrawer([&] {
    offer.reset();
    withdrawn = true;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_FALSE(withdrawn) << "the offer ended while its handler was running";
  release.set_value();
  withdrawer.join();
  caller.join();
  EXPECT_TRUE(finished);
  EXPECT_TRUE(withdrawn);
  Echo e;
  EXPECT_FALSE(LocalService<Echo>::call("/slow", e));
}

}  // namespace
}  // namespace sa_rl::ros_bridge
