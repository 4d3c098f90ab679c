// Paired statistics of evaluation cells: changed outcomes, the noise floor between sampling
// seeds, and the bootstrap interval of a paired difference against the normal approximation.
#include "bench/eval/paired.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace mtp::eval {
namespace {

TEST(Paired, ChangedOutcomesPairBySeedAndEnvSeed) {
  EpisodeOutcomes a, b;
  a[22] = {{10000, true}, {10001, false}, {10002, true}};
  a[42] = {{10000, true}};
  b[22] = {{10000, false}, {10001, false}, {10003, true}};  // 10003 has no partner
  b[62] = {{10000, true}};                                  // seed 62 has no partner
  const ChangeCount c = ChangedOutcomes(a, b);
  EXPECT_EQ(c.pairs, 2);
  EXPECT_EQ(c.changed, 1);
  EXPECT_DOUBLE_EQ(c.share(), 0.5);
}

TEST(Paired, NoiseFloorOverEveryPairOfSeeds) {
  EpisodeOutcomes cell;
  cell[22] = {{1, true}, {2, true}};
  cell[42] = {{1, true}, {2, false}};
  cell[62] = {{1, false}, {2, false}};
  // Pairs (22, 42): 1 of 2; (22, 62): 2 of 2; (42, 62): 1 of 2.
  const ChangeCount f = NoiseFloor(cell);
  EXPECT_EQ(f.pairs, 6);
  EXPECT_EQ(f.changed, 4);
  EpisodeOutcomes one;
  one[22] = cell[22];
  EXPECT_EQ(NoiseFloor(one).pairs, 0);
}

TEST(Paired, SeesByTheFloorRatioOrByAMovedSuccessRate) {
  const PairedDifference none{true, 100, 0.0, -0.05, 0.05};
  EXPECT_TRUE(Sees({30, 100}, {10, 100}, none));
  EXPECT_FALSE(Sees({29, 100}, {10, 100}, none));
  EXPECT_FALSE(Sees({4, 100}, {0, 100}, none));
  EXPECT_TRUE(Sees({5, 100}, {0, 100}, none));
  EXPECT_FALSE(Sees({0, 0}, {0, 100}, none));
  // A rare, seed-dependent success that no_image removes: 17% changed against a 34% floor, but
  // success fell by 0.17 with an interval below 0.
  EXPECT_TRUE(Sees({17, 100}, {34, 100}, {true, 100, -0.17, -0.24, -0.10}));
  EXPECT_FALSE(Sees({17, 100}, {34, 100}, {true, 100, -0.03, -0.08, 0.02}));
}

// a succeeds with p = 0.6 and b with 0.4, independently, on 400 env seeds (one sampling seed):
// d = a - b has mean 0.2 and variance 0.6*0.4 + 0.4*0.6 = 0.48, so the 95% interval of its mean is
// about +/- 1.96 sqrt(0.48 / 400) = +/- 0.068 around the sample mean.
TEST(Paired, BootstrapIntervalMatchesTheNormalApproximation) {
  std::mt19937_64 rng(7);
  std::bernoulli_distribution pa(0.6), pb(0.4);
  EpisodeOutcomes a, b;
  for (std::uint64_t e = 0; e < 400; ++e) {
    a[22][e] = pa(rng);
    b[22][e] = pb(rng);
  }
  const PairedDifference d = PairedSuccessDifference(a, b);
  ASSERT_TRUE(d.present);
  EXPECT_EQ(d.env_seeds, 400);
  double sum = 0, sq = 0;
  for (std::uint64_t e = 0; e < 400; ++e) {
    const double x = static_cast<double>(a[22][e]) - b[22][e];
    sum += x;
    sq += x * x;
  }
  const double mean = sum / 400, sd = std::sqrt(sq / 400 - mean * mean);
  EXPECT_NEAR(d.mean, mean, 1e-12);
  const double half = 1.959964 * sd / std::sqrt(400.0);
  EXPECT_NEAR(d.hi - d.lo, 2 * half, 0.15 * 2 * half);
  EXPECT_NEAR(0.5 * (d.lo + d.hi), mean, 0.2 * half);
  EXPECT_NEAR(mean, 0.2, 2.5 * std::sqrt(0.48 / 400));
  // Pure function of the outcomes.
  const PairedDifference again = PairedSuccessDifference(a, b);
  EXPECT_EQ(again.lo, d.lo);
  EXPECT_EQ(again.hi, d.hi);
  // The mean over two tasks: the same task twice has the same mean, a narrower-or-equal interval
  // would need independent tasks; two copies resampled independently shrink it by ~sqrt(2).
  const PairedDifference two = PairedMeanDifference({{&a, &b}, {&a, &b}});
  EXPECT_NEAR(two.mean, d.mean, 1e-12);
  EXPECT_NEAR(two.hi - two.lo, (d.hi - d.lo) / std::sqrt(2.0), 0.15 * (d.hi - d.lo));
  EXPECT_FALSE(PairedSuccessDifference(a, EpisodeOutcomes()).present);
}

}  // namespace
}  // namespace mtp::eval
