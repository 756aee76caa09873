#include <gtest/gtest.h>

#include <cmath>

#include "input_error.h"
#include "sa_rl/algorithms/prioritized_replay.h"

namespace sa_rl::algorithms {
namespace {

TEST(PrioritizedSampler, SamplesInProportionToPriorityToTheAlpha) {
  const int n = 7;  // not a power of two: empty leaves at the right edge
  PrioritizedSampler s(n, 0.5);
  for (int i = 0; i < n; ++i) s.on_insert(i);
  const std::vector<double> priorities = {1, 4, 9, 16, 0.25, 2, 100};
  std::vector<int64_t> slots(n);
  for (int i = 0; i < n; ++i) slots[i] = i;
  s.update(slots, priorities);
  double total = 0;
  for (double p : priorities) total += std::sqrt(p);
  Rng rng(1);
  std::vector<int> counts(n, 0);
  const int draws = 200000;
  for (int64_t slot : s.sample(draws, n, rng)) {
    ASSERT_GE(slot, 0);
    ASSERT_LT(slot, n);
    ++counts[slot];
  }
  for (int i = 0; i < n; ++i) {
    const double p = std::sqrt(priorities[i]) / total;
    EXPECT_NEAR(s.probability(i), p, 1e-12);
    // 5 standard deviations of a binomial count.
    EXPECT_NEAR(counts[i], draws * p, 5 * std::sqrt(draws * p * (1 - p))) << i;
  }
  EXPECT_EQ(s.max_priority(), 100);
}

TEST(PrioritizedSampler, ImportanceWeightsAndNewSlotsTakeTheMaxPriority) {
  PrioritizedSampler s(8, 0.6);
  for (int i = 0; i < 5; ++i) s.on_insert(i);
  s.update({0, 1, 2, 3, 4}, {1.0, 2.0, 3.0, 0.5, 5.0});
  s.on_insert(5);  // a new transition: the largest priority so far
  EXPECT_EQ(s.priority(5), 5.0);
  const int64_t size = 6;
  const std::vector<double> raw = {1.0, 2.0, 3.0, 0.5, 5.0, 5.0};
  double total = 0;
  for (double p : raw) total += std::pow(p, 0.6);
  const double beta = 0.4;
  double max_w = 0;
  for (double p : raw) max_w = std::max(max_w, std::pow(size * std::pow(p, 0.6) / total, -beta));
  const std::vector<float> w = s.weights({0, 3, 4}, beta, size);
  EXPECT_NEAR(w[0], std::pow(size * std::pow(1.0, 0.6) / total, -beta) / max_w, 1e-6);
  EXPECT_NEAR(w[1], 1.0, 1e-6);  // the smallest priority has the largest weight
  EXPECT_LT(w[2], w[0]);
  // Uniform priorities: every weight is 1; alpha 0: uniform sampling whatever the priorities.
  PrioritizedSampler flat(4, 0.0);
  for (int i = 0; i < 4; ++i) flat.on_insert(i);
  flat.update({0, 1}, {10.0, 0.1});
  for (float x : flat.weights({0, 1, 2, 3}, 1.0, 4)) EXPECT_NEAR(x, 1.0, 1e-6);
  EXPECT_THROW(s.update({0}, {0.0}), std::invalid_argument);
  EXPECT_THROW(s.update({0}, {std::nan("")}), std::invalid_argument);
  EXPECT_THROW(s.update({9}, {1.0}), std::out_of_range);
  Rng rng(0);
  EXPECT_THROW(PrioritizedSampler(8, 0.5).sample(4, 1, rng), std::logic_error);
}

TEST(PrioritizedSampler, SerializesItsPriorities) {
  PrioritizedSampler s(5, 0.5);
  for (int i = 0; i < 3; ++i) s.on_insert(i);
  s.update({1, 2}, {3.0, 0.5});
  const PrioritizedSampler back = PrioritizedSampler::deserialize(s.serialize(), 5, "per.bin");
  for (int i = 0; i < 5; ++i) EXPECT_EQ(back.priority(i), s.priority(i));
  EXPECT_EQ(back.max_priority(), 3.0);
  EXPECT_NEAR(back.probability(1), s.probability(1), 1e-15);
  EXPECT_NE(test::input_error_of([&] {
              PrioritizedSampler::deserialize(s.serialize(), 6, "per.bin");
            }).find("per.bin: capacity 5"),
            std::string::npos);
  std::string cut = s.serialize();
  cut.pop_back();
  EXPECT_NE(test::input_error_of([&] {
              PrioritizedSampler::deserialize(cut, 5, "per.bin");
            }).find("truncated"),
            std::string::npos);
}

TEST(PrioritizedSampler, BetaAnnealsLinearlyToOne) {
  EXPECT_DOUBLE_EQ(per_beta_at(0.4, 80000, 6000000, 0), 0.4);
  EXPECT_DOUBLE_EQ(per_beta_at(0.4, 80000, 6000000, 80000), 0.4);
  EXPECT_NEAR(per_beta_at(0.4, 0, 100, 50), 0.7, 1e-12);
  EXPECT_DOUBLE_EQ(per_beta_at(0.4, 0, 100, 500), 1.0);
}

}  // namespace
}  // namespace sa_rl::algorithms
