// The flow-accuracy suite: end-point error and time of flow methods on
//   (1) synthetic textured motions with exact analytic ground truth (flow/synthetic.h), and
//   (2) consecutive frame pairs of scripted-expert rollouts of the five tasks, with the
//       renderer's ground-truth flow (sim/render/gt_flow.h),
// and its Markdown report (`mtpbench flow-accuracy`, results/flow_accuracy.md).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace mtp::eval {

struct FlowAccuracyOptions {
  std::vector<std::string> methods;  // flow::FlowMethods() names; empty = all of them
  int size = 128;                    // synthetic image side, px
  int seeds = 2;                     // synthetic textures per motion
  int episodes = 2;                  // expert episodes per task (seeds seed*1000+1, +2, ...)
  int pairs_per_episode = 10;
  int stride = 4;  // keep every stride-th step of a rollout (from step stride / 2 on)
  std::uint64_t seed = 0;
  bool rollouts = true;         // false: synthetic pairs only (no renderer needed)
  std::string write_test_data;  // "" or a folder for the first rollout pair(s) of each task
  int test_pairs_per_task = 1;
  int repeat = 3;  // timed runs per pair; the fastest counts
};

// One frame pair of the suite (its images are not kept).
struct FlowAccuracyPair {
  std::string group;  // "synthetic" or the task name
  std::string name;   // "<motion> seed <s>" or "<task> seed <seed> step <t>"
};

// One method on one pair.
struct FlowPairScore {
  double epe_all = 0;    // px, mean over every pixel
  double epe_valid = 0;  // px, mean over pixels with defined, visible ground truth
  double ms = 0;         // wall clock of one Compute, fastest of `repeat`
  double cpu_ms = 0;     // process CPU time (all threads) of that Compute, fastest of `repeat`
};

struct FlowAccuracyResult {
  std::vector<std::string> methods;  // as evaluated (options.methods, or all)
  std::vector<FlowAccuracyPair> pairs;
  std::map<std::string, std::vector<FlowPairScore>> scores;  // method -> one per pair
  std::string device;                                        // renderer ("" without rollouts)
  std::string rollout_note;  // why rollout pairs were skipped ("" if they were not)
};

// Generates the pairs, optionally writes the test pairs, and times every method on every pair.
// InputError for an unknown method; a renderer that cannot start (SystemError) skips the
// rollout pairs with a note instead of failing.
FlowAccuracyResult RunFlowAccuracy(const FlowAccuracyOptions& options);

// The Markdown report of a run: how it was made (`command`, the build's commit, date, machine,
// pairs, timing rule), the summary table with the fast-vs-tvl1 target, and per-motion and
// per-task tables.
std::string FlowAccuracyMarkdown(const FlowAccuracyResult& result,
                                 const FlowAccuracyOptions& options, const std::string& command);

}  // namespace mtp::eval
