#include "bench/eval/job_graph.h"

#include <algorithm>
#include <limits>

#include "common/error.h"

namespace mtp::eval {

int FirstReadyJob(const std::vector<SuiteJob>& jobs, const std::vector<bool>& started,
                  const std::vector<bool>& done) {
  for (size_t j = 0; j < jobs.size(); ++j) {
    if (started[j]) continue;
    if (std::all_of(jobs[j].deps.begin(), jobs[j].deps.end(), [&](int d) { return done[d]; }))
      return static_cast<int>(j);
  }
  return -1;
}

SimulatedSchedule SimulateSchedule(const std::vector<SuiteJob>& jobs, int ranks) {
  if (ranks < 1) throw InputError(Msg("--ranks: must be >= 1, got ", ranks));
  const size_t n = jobs.size();
  for (size_t j = 0; j < n; ++j)
    for (int d : jobs[j].deps) MTP_CHECK(d >= 0 && static_cast<size_t>(d) < j);
  SimulatedSchedule s;
  s.ranks = ranks;
  s.rank_of.assign(n, -1);
  s.start_of.assign(n, 0.0);
  std::vector<bool> started(n, false), done(n, false);
  std::vector<int> running(ranks, -1);  // job on each rank
  std::vector<double> end_of(n, 0.0);
  double t = 0.0;
  size_t finished = 0;
  while (finished < n) {
    for (int r = 0; r < ranks; ++r) {
      if (running[r] >= 0) continue;
      const int j = FirstReadyJob(jobs, started, done);
      if (j < 0) break;
      started[j] = true;
      running[r] = j;
      s.rank_of[j] = r;
      s.start_of[j] = t;
      end_of[j] = t + jobs[j].cost;
      s.busy_seconds += jobs[j].cost;
    }
    double next = std::numeric_limits<double>::infinity();
    for (int j : running)
      if (j >= 0) next = std::min(next, end_of[j]);
    MTP_CHECK(next < std::numeric_limits<double>::infinity());  // acyclic: something runs
    t = next;
    for (int& j : running) {
      if (j >= 0 && end_of[j] <= t) {
        done[j] = true;
        ++finished;
        j = -1;
      }
    }
  }
  s.wall_seconds = t;
  s.idle_share = t > 0 ? (ranks * t - s.busy_seconds) / (ranks * t) : 0.0;
  return s;
}

}  // namespace mtp::eval
