// Paired statistics over the episodes of evaluation cells: two cells of one suite run the same
// env seeds (the same initial states) with the same sampling seeds, so their episodes pair up one
// to one. From the pairs: how many outcomes a condition changes against clean (the vision check),
// how many differ between two sampling seeds of one cell (its noise floor), and differences of
// success rates with bootstrap intervals over env seeds (the episodes of a cell share their
// initial states across sampling seeds, so env seeds are the independent units).
#pragma once

#include <cstdint>
#include <map>
#include <utility>
#include <vector>

namespace mtp::eval {

// One cell's outcomes: sampling seed -> env seed -> success at any step.
using EpisodeOutcomes = std::map<std::uint64_t, std::map<std::uint64_t, bool>>;

struct ChangeCount {
  int changed = 0, pairs = 0;
  double share() const { return pairs > 0 ? static_cast<double>(changed) / pairs : 0.0; }
};

// Episodes of `a` and `b` with the same (sampling seed, env seed) whose outcomes differ.
ChangeCount ChangedOutcomes(const EpisodeOutcomes& a, const EpisodeOutcomes& b);
// Over every pair of sampling seeds of one cell and every env seed both ran: outcomes that
// differ. What the policy's own sampling noise changes; 0 of n for a policy that samples nothing.
ChangeCount NoiseFloor(const EpisodeOutcomes& cell);

struct PairedDifference {
  bool present = false;
  int env_seeds = 0;          // env seeds both cells ran
  double mean = 0.0;          // success rate of a minus that of b
  double lo = 0.0, hi = 0.0;  // 95% percentile bootstrap interval
};
// Success of `a` minus success of `b` over the env seeds both ran (per env seed, the mean over
// the sampling seeds each ran it with), with a percentile bootstrap over env seeds: `resamples`
// draws from mt19937_64(seed), so the interval is a pure function of the outcomes.
PairedDifference PairedSuccessDifference(const EpisodeOutcomes& a, const EpisodeOutcomes& b,
                                         int resamples = 2000, std::uint64_t seed = 1);
// The vision check of a (method, task): a policy "sees" when the constant image of no_image
// changes its outcomes beyond what its own sampling noise does, by either of two signs: the
// outcomes no_image changes are at least kVisionFactor times the noise floor's share (and at
// least kVisionMinShare of them), or the paired success difference no_image - clean has a 95%
// interval that excludes 0. The second catches a policy whose successes are rare and vary with
// the sampling seed: its floor is ~2p(1 - p), above the share p that no_image can change even
// when it removes every success.
inline constexpr double kVisionFactor = 3.0, kVisionMinShare = 0.05;
bool Sees(const ChangeCount& no_image, const ChangeCount& floor,
          const PairedDifference& no_image_minus_clean);

// The same for the mean over several tasks of (a - b): `pairs` holds one (a, b) per task; each
// bootstrap draw resamples every task's env seeds on its own (tasks do not share initial states).
// Absent unless every task has common env seeds.
PairedDifference PairedMeanDifference(
    const std::vector<std::pair<const EpisodeOutcomes*, const EpisodeOutcomes*>>& pairs,
    int resamples = 2000, std::uint64_t seed = 1);

}  // namespace mtp::eval
