#include "bench/eval/paired.h"

#include <algorithm>
#include <random>
#include <vector>

namespace mtp::eval {

ChangeCount ChangedOutcomes(const EpisodeOutcomes& a, const EpisodeOutcomes& b) {
  ChangeCount c;
  for (const auto& [seed, episodes] : a) {
    auto other = b.find(seed);
    if (other == b.end()) continue;
    for (const auto& [env_seed, success] : episodes) {
      auto e = other->second.find(env_seed);
      if (e == other->second.end()) continue;
      ++c.pairs;
      c.changed += success != e->second;
    }
  }
  return c;
}

ChangeCount NoiseFloor(const EpisodeOutcomes& cell) {
  ChangeCount c;
  for (auto i = cell.begin(); i != cell.end(); ++i) {
    for (auto j = std::next(i); j != cell.end(); ++j) {
      for (const auto& [env_seed, success] : i->second) {
        auto e = j->second.find(env_seed);
        if (e == j->second.end()) continue;
        ++c.pairs;
        c.changed += success != e->second;
      }
    }
  }
  return c;
}

bool Sees(const ChangeCount& no_image, const ChangeCount& floor,
          const PairedDifference& no_image_minus_clean) {
  if (no_image.pairs == 0) return false;
  constexpr double kEps = 1e-12;  // 30 of 100 against 3 x 10 of 100 is "at least 3x"
  const double share = no_image.share();
  const bool beyond_floor =
      share >= kVisionMinShare - kEps && share >= kVisionFactor * floor.share() - kEps;
  const auto& d = no_image_minus_clean;
  const bool success_moved = d.present && (d.hi < 0.0 || d.lo > 0.0);
  return beyond_floor || success_moved;
}

namespace {

// env seed -> mean success over the sampling seeds that ran it.
std::map<std::uint64_t, double> PerEnvSeed(const EpisodeOutcomes& cell) {
  std::map<std::uint64_t, std::pair<int, int>> counts;
  for (const auto& [seed, episodes] : cell)
    for (const auto& [env_seed, success] : episodes) {
      counts[env_seed].first += success;
      ++counts[env_seed].second;
    }
  std::map<std::uint64_t, double> out;
  for (const auto& [env_seed, c] : counts) out[env_seed] = static_cast<double>(c.first) / c.second;
  return out;
}

// Per task, the per-env-seed differences of a and b.
std::vector<double> Differences(const EpisodeOutcomes& a, const EpisodeOutcomes& b) {
  const auto pa = PerEnvSeed(a), pb = PerEnvSeed(b);
  std::vector<double> d;
  for (const auto& [env_seed, rate] : pa) {
    auto e = pb.find(env_seed);
    if (e != pb.end()) d.push_back(rate - e->second);
  }
  return d;
}

double Mean(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return s / v.size();
}

}  // namespace

PairedDifference PairedSuccessDifference(const EpisodeOutcomes& a, const EpisodeOutcomes& b,
                                         int resamples, std::uint64_t seed) {
  return PairedMeanDifference({{&a, &b}}, resamples, seed);
}

PairedDifference PairedMeanDifference(
    const std::vector<std::pair<const EpisodeOutcomes*, const EpisodeOutcomes*>>& pairs,
    int resamples, std::uint64_t seed) {
  PairedDifference out;
  std::vector<std::vector<double>> d;
  for (const auto& [a, b] : pairs) {
    d.push_back(Differences(*a, *b));
    if (d.back().empty()) return out;
    out.env_seeds += static_cast<int>(d.back().size());
  }
  if (d.empty()) return out;
  out.present = true;
  for (const auto& task : d) out.mean += Mean(task) / d.size();
  std::mt19937_64 rng(seed);
  std::vector<double> means(std::max(1, resamples));
  for (double& m : means) {
    m = 0.0;
    for (const auto& task : d) {
      std::uniform_int_distribution<size_t> pick(0, task.size() - 1);
      double s = 0.0;
      for (size_t i = 0; i < task.size(); ++i) s += task[pick(rng)];
      m += s / task.size() / d.size();
    }
  }
  std::sort(means.begin(), means.end());
  auto quantile = [&](double q) {
    const double pos = q * (means.size() - 1);
    const size_t lo = static_cast<size_t>(pos);
    const size_t hi = std::min(lo + 1, means.size() - 1);
    return means[lo] + (pos - lo) * (means[hi] - means[lo]);
  };
  out.lo = quantile(0.025);
  out.hi = quantile(0.975);
  return out;
}

}  // namespace mtp::eval
