// The list-scheduling simulation of a suite's job graph, on a graph small enough to schedule by
// hand: demos (10 s), train A (100 s), 3 cells of A (5 s each), train B (60 s), 3 cells of B.
#include "bench/eval/job_graph.h"

#include <gtest/gtest.h>

#include "common/error.h"

namespace mtp::eval {
namespace {

std::vector<SuiteJob> HandGraph() {
  std::vector<SuiteJob> jobs;
  auto add = [&](SuiteJob::Kind kind, double cost, std::vector<int> deps) {
    SuiteJob j;
    j.kind = kind;
    j.cost = cost;
    j.deps = std::move(deps);
    jobs.push_back(j);
    return static_cast<int>(jobs.size()) - 1;
  };
  const int demos = add(SuiteJob::Kind::kDemos, 10, {});
  const int a = add(SuiteJob::Kind::kTrain, 100, {demos});
  for (int i = 0; i < 3; ++i) add(SuiteJob::Kind::kCell, 5, {a});
  const int b = add(SuiteJob::Kind::kTrain, 60, {demos});
  for (int i = 0; i < 3; ++i) add(SuiteJob::Kind::kCell, 5, {b});
  return jobs;
}

TEST(SimulateSchedule, OneRankRunsEverythingInPlanOrderWithoutIdling) {
  const auto s = SimulateSchedule(HandGraph(), 1);
  EXPECT_DOUBLE_EQ(s.wall_seconds, 200.0);  // 10 + 100 + 15 + 60 + 15
  EXPECT_DOUBLE_EQ(s.busy_seconds, 200.0);
  EXPECT_DOUBLE_EQ(s.idle_share, 0.0);
  for (size_t j = 1; j < s.start_of.size(); ++j) EXPECT_GT(s.start_of[j], s.start_of[j - 1]);
}

TEST(SimulateSchedule, TwoRanksTrainInParallelAndWaitForDependencies) {
  // t=0: rank 0 demos, rank 1 waits. t=10: rank 0 train A (to 110), rank 1 train B (to 70).
  // t=70..85: rank 1 the 3 cells of B, then waits. t=110: A's cells on ranks 0, 1, then 0 -> 120.
  const auto s = SimulateSchedule(HandGraph(), 2);
  EXPECT_DOUBLE_EQ(s.wall_seconds, 120.0);
  EXPECT_DOUBLE_EQ(s.idle_share, 40.0 / 240.0);  // 2 x 120 rank-seconds, 200 busy
  EXPECT_EQ(s.rank_of[1], 0);                    // train A
  EXPECT_EQ(s.rank_of[5], 1);                    // train B
  EXPECT_DOUBLE_EQ(s.start_of[5], 10.0);
  EXPECT_DOUBLE_EQ(s.start_of[6], 70.0);  // first cell of B
  EXPECT_DOUBLE_EQ(s.start_of[2], 110.0);
  EXPECT_DOUBLE_EQ(s.start_of[4], 115.0);
  EXPECT_EQ(s.rank_of[4], 0);
}

TEST(SimulateSchedule, MoreRanksThanWorkLeaveTheCriticalPath) {
  // The critical path demos -> train A -> one cell is 115 s; the surplus ranks only idle.
  const auto s = SimulateSchedule(HandGraph(), 8);
  EXPECT_DOUBLE_EQ(s.wall_seconds, 115.0);
  EXPECT_DOUBLE_EQ(s.idle_share, (8 * 115.0 - 200.0) / (8 * 115.0));
}

TEST(SimulateSchedule, EmptyGraphAndBadRanks) {
  const auto s = SimulateSchedule({}, 4);
  EXPECT_DOUBLE_EQ(s.wall_seconds, 0.0);
  EXPECT_DOUBLE_EQ(s.idle_share, 0.0);
  EXPECT_THROW(SimulateSchedule(HandGraph(), 0), InputError);
}

TEST(FirstReadyJob, TakesTheFirstJobInPlanOrderWhoseDependenciesAreDone) {
  const auto jobs = HandGraph();
  std::vector<bool> started(jobs.size(), false), done(jobs.size(), false);
  EXPECT_EQ(FirstReadyJob(jobs, started, done), 0);
  started[0] = true;
  EXPECT_EQ(FirstReadyJob(jobs, started, done), -1);  // both trainings wait for the demos
  done[0] = true;
  EXPECT_EQ(FirstReadyJob(jobs, started, done), 1);
  started[1] = true;
  EXPECT_EQ(FirstReadyJob(jobs, started, done), 5);  // A's cells wait for A; B is next
}

}  // namespace
}  // namespace mtp::eval
