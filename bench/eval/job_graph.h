// The work of a suite as an explicit job graph: Demos(task), Train(task, method) after its
// Demos, Cell(task, method, condition, seed) after its Train, each with an estimated cost. The
// single-process suite walks the jobs in plan order; an MPI suite (bench/eval/mpi_comm.h) hands
// ready jobs to free ranks with the same rule the list-scheduling simulation below uses.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace mtp::eval {

struct SuiteJob {
  enum class Kind { kDemos, kTrain, kCell };
  Kind kind = Kind::kCell;
  std::string name;       // for logs and errors, e.g. "train PushCube fp"
  std::vector<int> deps;  // indices of jobs (earlier in the list) that must finish first
  double cost = 0.0;      // estimated seconds
  std::string task;
  size_t method = 0;  // index into Suite::methods (kTrain, kCell)
  size_t index = 0;   // the suite's own index of the training or cell this job does
};

// The first job in list order that is not started and whose dependencies are all done; -1 if
// none is ready. `started` and `done` are indexed like `jobs`.
int FirstReadyJob(const std::vector<SuiteJob>& jobs, const std::vector<bool>& started,
                  const std::vector<bool>& done);

struct SimulatedSchedule {
  int ranks = 1;
  double wall_seconds = 0.0;  // until the last job ends
  double busy_seconds = 0.0;  // sum of the job costs
  double idle_share = 0.0;    // idle rank-seconds / (ranks x wall)
  std::vector<int> rank_of;   // per job: the rank that ran it
  std::vector<double> start_of;
};

// List scheduling of `jobs` on `ranks` identical ranks: whenever ranks are free (lowest rank
// first) each takes FirstReadyJob; a job runs for exactly its cost. InputError if ranks < 1;
// MTP_CHECK that every dependency points to an earlier job.
SimulatedSchedule SimulateSchedule(const std::vector<SuiteJob>& jobs, int ranks);

}  // namespace mtp::eval
