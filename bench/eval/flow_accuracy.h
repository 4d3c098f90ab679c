// The flow-accuracy suite: end-point error and time of flow methods on
//   (1) synthetic textured motions with exact analytic ground truth (flow/synthetic.h), and
//   (2) consecutive frame pairs of scripted-expert rollouts of the five tasks, with the
//       renderer's ground-truth flow (sim/render/gt_flow.h), at the side a policy with
//       obs.image_size = size sees them,
// its Markdown report (`mtpbench flow-accuracy`, results/flow_accuracy.md) and the per-method
// summary CSV beside it, which the results tables read for a table whose rows differ in their
// optical-flow method (bench/eval/tables.h).
#pragma once

#include <cmath>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "flow/estimator.h"

namespace mtp::eval {

// Edges (px, at the pairs' side) of the bands of true speed the report splits rollout pixels
// into: static (< 0.05), slow, moving, fast, and >= 3 px.
inline const std::vector<double> kRolloutSpeedEdges = {0.05, 0.5, 1.5, 3.0};
// The first band the report's per-task table counts as moving: true speed from
// kRolloutSpeedEdges[kFirstMovingBand - 1] = 0.5 px on.
inline constexpr std::size_t kFirstMovingBand = 2;

struct FlowAccuracyOptions {
  std::vector<std::string> methods;  // flow::FlowMethods() names; empty = all of them
  // Side of every pair, px: synthetic textures are drawn at it; rollout frames (rendered at the
  // policy camera's 128) and their ground truth are resized to it as the policies' flow input
  // is (policy::ResizeFrames, policy::ResizeGroundTruthFlow; the valid mask keeps a pixel whose
  // whole area is valid).
  int size = 128;
  int seeds = 2;     // synthetic textures per motion
  int episodes = 2;  // expert episodes per task (seeds seed*1000+1, +2, ...)
  int pairs_per_episode = 10;
  int stride = 4;  // keep every stride-th step of a rollout (from step stride / 2 on)
  std::uint64_t seed = 0;
  // Visual perturbation of the rollout frames (tasks::ConditionNames()): the experts move as in
  // clean, and the truth stays the renderer's flow of the scene's motion, so a condition
  // measures how far the light (or a distractor) moves each estimator's flow.
  std::string condition = "clean";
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
  // The renderer's exact flow, one per rollout pair (after the synthetic ones): EPE 0 by
  // construction, the time of rendering and resizing it (what the gt flow method costs a
  // rollout step).
  std::vector<FlowPairScore> gt;
  // Rollout pairs' valid pixels by band of true speed (kRolloutSpeedEdges), per method and task.
  std::map<std::string, std::map<std::string, flow::SpeedBandError>> speed_bands;
  int size = 0;              // of the pairs (FlowAccuracyOptions::size)
  std::string device;        // renderer ("" without rollouts)
  std::string rollout_note;  // why rollout pairs were skipped ("" if they were not)
};

// Generates the pairs, optionally writes the test pairs, and times every method on every pair.
// InputError for an unknown method; a renderer that cannot start (SystemError) skips the
// rollout pairs with a note instead of failing.
FlowAccuracyResult RunFlowAccuracy(const FlowAccuracyOptions& options);

// The Markdown report of a run: how it was made (`command`, the build's commit, date, machine,
// pairs, timing rule), the summary table with the fast-vs-tvl1 target, per-motion and per-task
// tables, and the rollout pixels' EPE by band of true speed (pooled, and per task for the
// moving bands).
std::string FlowAccuracyMarkdown(const FlowAccuracyResult& result,
                                 const FlowAccuracyOptions& options, const std::string& command);

// ---- The per-method summary and its CSV ----------------------------------------------------

// One method over a run: the report's summary row. NaN: not measured (no rollout pairs; gt has
// no synthetic pairs and no estimator run).
struct FlowMethodSummary {
  std::string method;  // a flow::FlowMethods() name, or "gt" (the renderer's exact flow)
  int size = 0;        // side of the pairs, px
  double synthetic_epe_valid = NAN, rollout_epe_valid = NAN, rollout_epe_all = NAN;  // px, mean
  double wall_ms = NAN, cpu_ms = NAN;  // median per pair (all pairs; gt: its rollout pairs)
};
// One per evaluated method in order, then "gt" when the run has rollout pairs.
std::vector<FlowMethodSummary> SummarizeFlowAccuracy(const FlowAccuracyResult& result);
// Columns method,size,synthetic_epe_valid,rollout_epe_valid,rollout_epe_all,wall_ms,cpu_ms (an
// unmeasured value empty).
std::string FlowAccuracySummaryCsv(const std::vector<FlowMethodSummary>& rows);
// Parses what FlowAccuracySummaryCsv wrote, by method. InputError naming the file and line for
// a malformed line or a file that cannot be read.
std::map<std::string, FlowMethodSummary> ReadFlowAccuracySummary(const std::string& path);
// Where a report's summary goes: `report` with its extension replaced by .csv.
std::string FlowAccuracySummaryPath(const std::string& report);

}  // namespace mtp::eval
