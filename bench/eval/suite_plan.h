// What a suite run decides before any work (bench/eval/suite.h's RunSuite in its parts): the
// shared helpers of the suite files, the plan (paths, what is done, the missing jobs with their
// costs) and the locks a run holds.
//   suite.cc        the suite file's schema and validation, store paths
//   suite_costs.cc  the cost model the plan estimates with
//   suite_plan.cc   planning: trainings, cells (every existing record checked), demos, jobs
//   suite_run.cc    the job runner and the schedulers (one process, threads, MPI ranks)
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "bench/eval/job_graph.h"
#include "bench/eval/record.h"
#include "bench/eval/suite.h"
#include "common/files.h"
#include "policy/config.h"

namespace mtp::eval {

// The fully built (not yet trained) config of a method on a task.
policy::PolicyConfig MethodConfig(const Suite& suite, const SuiteMethod& m,
                                  const std::string& task);
// A stored config as the planned one is compared with: training fills the dimensions in from
// the data, so a planned 0 ("from the data") matches any stored value.
policy::PolicyConfig AsPlanned(policy::PolicyConfig stored, const policy::PolicyConfig& planned);
// The demonstration file inside a finished demos folder ("" if the folder is absent).
std::string DemosFile(const std::string& dir);
// Control steps of one episode of `task` in this suite.
int EpisodeSteps(const Suite& suite, const std::string& task);
// "12 s", "3.5 min", "2.1 h".
std::string FormatDuration(double s);

struct PlannedCell {
  CellIdentity id;
  std::string record_path;
  size_t method = 0;
  bool done = false;
  bool orphan = false;  // a record whose checkpoint is not in the store
  // Done by another suite's record (Suite::reuse), copied in when the run starts ("" = none).
  std::string reuse_from;
};

struct Training {
  std::string task, ckpt;
  size_t method;
  int64_t done_steps = 0, total_steps = 0;
};

// Everything RunSuite decided before doing any work: paths, what is done, the missing jobs.
struct SuitePlan {
  std::string out, store, records_dir;
  EvalSettings settings;
  std::vector<std::string> demos_missing;
  std::vector<Training> trainings;
  std::vector<PlannedCell> cells;
  // (task, method index) -> the checkpoint its cells evaluate (trained or given as a file).
  std::map<std::pair<std::string, size_t>, std::string> ckpt_of;
  std::vector<SuiteJob> jobs;  // the missing work in plan order (demos, then per pair)
  int todo = 0;                // missing cells
  double estimated_seconds = 0.0;
};

// The results folder and the store of a run: --out (default results/<suite>) and --store
// (default a "store" folder beside the results folder); InputError unless both can be written.
std::pair<std::string, std::string> SuiteFolders(const Suite& suite, const SuiteOptions& options);

// The locks a run holds on its results folder and its store, so that a second run on either
// stops at once (instead of training and evaluating the same things twice).
struct SuiteLocks {
  SuiteLocks(const Suite& suite, const SuiteOptions& options);
  std::unique_ptr<FolderLock> results, store_lock;
};

// Copies the records the plan takes from other suites (PlannedCell::reuse_from) into this
// suite's records folder, under this suite's cell block, their provenance naming the source.
void WriteReusedRecords(const SuitePlan& p);

// Checks every input and existing record, lists the missing jobs with their costs and (when
// `print`) prints the plan.
SuitePlan MakePlan(const Suite& suite, const SuiteOptions& options, bool print);

}  // namespace mtp::eval
