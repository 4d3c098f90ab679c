// The flow-accuracy suite as a library (what `mtpbench flow-accuracy` runs): on synthetic pairs
// the result holds one score per method and pair, an exact translation is recovered, the report
// has its sections and one row per motion, and the summary CSV round-trips; rollout pairs at a
// policy's size match their resized truth.
#include "bench/eval/flow_accuracy.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "common/error.h"
#include "flow/synthetic.h"
#include "tests/temp_dir.h"

namespace mtp::eval {
namespace {

FlowAccuracyOptions SmallOptions() {
  FlowAccuracyOptions o;
  o.methods = {"farneback", "fast"};
  o.size = 64;
  o.seeds = 1;
  o.rollouts = false;
  o.repeat = 1;
  return o;
}

TEST(FlowAccuracy, SyntheticRunScoresEveryMethodOnEveryPair) {
  const FlowAccuracyResult r = RunFlowAccuracy(SmallOptions());
  const auto motions = flow::StandardMotions();
  ASSERT_EQ(r.pairs.size(), motions.size());
  EXPECT_EQ(r.methods, (std::vector<std::string>{"farneback", "fast"}));
  EXPECT_TRUE(r.device.empty());
  EXPECT_TRUE(r.rollout_note.empty());
  for (std::size_t i = 0; i < r.pairs.size(); ++i) {
    EXPECT_EQ(r.pairs[i].group, "synthetic");
    EXPECT_EQ(r.pairs[i].name, motions[i].name + " seed 0");
  }
  for (const std::string& m : r.methods) {
    ASSERT_EQ(r.scores.at(m).size(), r.pairs.size()) << m;
    for (const FlowPairScore& s : r.scores.at(m)) {
      EXPECT_TRUE(std::isfinite(s.epe_valid)) << m;
      EXPECT_GE(s.epe_all, 0) << m;
      EXPECT_GT(s.ms, 0) << m;
    }
  }
  // A small whole-image translation is easy: our TV-L1 gets it to well under a pixel.
  EXPECT_LT(r.scores.at("fast")[0].epe_valid, 1.0) << r.pairs[0].name;
}

TEST(FlowAccuracy, ReportHasItsSectionsAndOneRowPerMotion) {
  const FlowAccuracyOptions o = SmallOptions();
  const FlowAccuracyResult r = RunFlowAccuracy(o);
  const std::string md = FlowAccuracyMarkdown(r, o, "mtpbench flow-accuracy --test");
  for (const char* part : {"# Optical-flow accuracy and speed",
                           "- command: `mtpbench "
                           "flow-accuracy --test`",
                           "- commit: ", "## Summary", "| fast |", "| farneback |",
                           "## Synthetic motions", "Reproduce: `mtpbench flow-accuracy --test`"})
    EXPECT_NE(md.find(part), std::string::npos) << part;
  for (const auto& m : flow::StandardMotions())
    EXPECT_NE(md.find("| " + m.name + " | 1 |"), std::string::npos) << m.name;
  // No rollouts, no tvl1: no per-task table and no target line.
  EXPECT_EQ(md.find("Rollout pairs, per task"), std::string::npos);
  EXPECT_EQ(md.find("**Target**"), std::string::npos);
}

TEST(FlowAccuracy, UnknownMethodIsAnInputError) {
  FlowAccuracyOptions o = SmallOptions();
  o.methods = {"fast", "nope"};
  EXPECT_THROW(RunFlowAccuracy(o), InputError);
}

// The summary CSV reads back as written (4 decimals; an unmeasured value stays unmeasured), and
// a malformed line is an InputError naming the file and the line.
TEST(FlowAccuracy, SummaryCsvRoundTripsAndNamesABadLine) {
  const FlowAccuracyResult r = RunFlowAccuracy(SmallOptions());
  const std::vector<FlowMethodSummary> rows = SummarizeFlowAccuracy(r);
  ASSERT_EQ(rows.size(), 2u);  // no rollout pairs: no gt row
  test::TempDir dir("flow_summary");
  const std::string path = (dir.path() / "summary.csv").string();
  std::ofstream(path) << FlowAccuracySummaryCsv(rows);
  const auto back = ReadFlowAccuracySummary(path);
  ASSERT_EQ(back.size(), 2u);
  for (const FlowMethodSummary& s : rows) {
    const FlowMethodSummary& b = back.at(s.method);
    EXPECT_EQ(b.size, 64);
    EXPECT_TRUE(std::isfinite(s.synthetic_epe_valid));
    EXPECT_NEAR(b.synthetic_epe_valid, s.synthetic_epe_valid, 5e-5);
    EXPECT_NEAR(b.wall_ms, s.wall_ms, 5e-5);
    EXPECT_TRUE(std::isnan(s.rollout_epe_valid));
    EXPECT_TRUE(std::isnan(b.rollout_epe_valid));
  }
  std::ofstream(path) << FlowAccuracySummaryCsv({}) << "fast,48,0.1,abc,0.1,1,1\n";
  try {
    ReadFlowAccuracySummary(path);
    FAIL() << "no error";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find("line 2: 'abc' is not a number"), std::string::npos) << what;
  }
  EXPECT_THROW(ReadFlowAccuracySummary((dir.path() / "none.csv").string()), InputError);
}

// Rollout pairs at a policy's 48 px: frames and the renderer's truth are resized together, so
// the fast flow stays within a fraction of a pixel of it; the truth's own row costs its render.
// One rollout pair per task at a policy's 48 px, the fast flow only.
FlowAccuracyOptions RolloutOptions() {
  FlowAccuracyOptions o = SmallOptions();
  o.methods = {"fast"};
  o.size = 48;
  o.episodes = 1;
  o.pairs_per_episode = 1;
  o.rollouts = true;
  return o;
}

TEST(FlowAccuracy, RolloutPairsAtThePolicySizeMatchTheirTruth) {
  const FlowAccuracyOptions o = RolloutOptions();
  const FlowAccuracyResult r = RunFlowAccuracy(o);
  ASSERT_TRUE(r.rollout_note.empty()) << r.rollout_note;
  EXPECT_EQ(r.gt.size(), 5u);  // one pair per task
  const std::vector<FlowMethodSummary> rows = SummarizeFlowAccuracy(r);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].method, "gt");
  EXPECT_EQ(rows[1].rollout_epe_valid, 0.0);
  EXPECT_GT(rows[1].wall_ms, 0.0);
  EXPECT_EQ(rows[0].size, 48);
  EXPECT_LT(rows[0].rollout_epe_valid, 0.3);
}

// A condition perturbs the rollout frames: under no_image (one constant frame) the estimated
// flow is zero, so its EPE is the truth's own mean magnitude, above clean's; the green light
// changes the frames and so the flow; an unknown condition is an input error.
TEST(FlowAccuracy, ConditionPerturbsTheRolloutFrames) {
  FlowAccuracyOptions o = RolloutOptions();
  auto rollout_epe = [&](const std::string& condition) {
    o.condition = condition;
    const FlowAccuracyResult r = RunFlowAccuracy(o);
    EXPECT_TRUE(r.rollout_note.empty()) << r.rollout_note;
    return SummarizeFlowAccuracy(r).at(0).rollout_epe_valid;
  };
  const double clean = rollout_epe("clean");
  const double grey = rollout_epe("no_image");
  const double green = rollout_epe("green_light");
  EXPECT_GT(grey, clean);
  EXPECT_NE(green, clean);
  o.condition = "purple_light";
  EXPECT_THROW(RunFlowAccuracy(o), InputError);
}

// Under no_image the estimated flow is 0, so each speed band's EPE is its pixels' mean true
// speed, between the band's edges; the bands count the same pixels for every method, and the
// report has the pooled and the per-task table.
TEST(FlowAccuracy, SpeedBandsOfAZeroFlowAreTheirTrueSpeeds) {
  FlowAccuracyOptions o = RolloutOptions();
  o.methods = {"fast", "farneback"};
  o.condition = "no_image";
  const FlowAccuracyResult r = RunFlowAccuracy(o);
  ASSERT_TRUE(r.rollout_note.empty()) << r.rollout_note;
  const std::vector<double>& e = kRolloutSpeedEdges;
  ASSERT_EQ(r.speed_bands.at("fast").size(), 5u);  // one per task
  long moving = 0;
  for (const auto& [task, bands] : r.speed_bands.at("fast")) {
    ASSERT_EQ(bands.pixels.size(), e.size() + 1) << task;
    EXPECT_EQ(bands.pixels, r.speed_bands.at("farneback").at(task).pixels) << task;
    for (std::size_t b = 0; b <= e.size(); ++b) {
      if (bands.pixels[b] == 0) continue;
      EXPECT_GE(bands.Mean(b), b == 0 ? 0.0 : e[b - 1] - 1e-6) << task << " band " << b;
      if (b < e.size()) {
        EXPECT_LT(bands.Mean(b), e[b]) << task << " band " << b;
      }
    }
    for (std::size_t b = kFirstMovingBand; b <= e.size(); ++b) moving += bands.pixels[b];
  }
  EXPECT_GT(moving, 0);  // the experts move something by half a pixel or more
  const std::string md = FlowAccuracyMarkdown(r, o, "mtpbench flow-accuracy --test");
  const std::string all_tasks = "| all tasks | " + std::to_string(moving) + " |";
  for (const char* part :
       {"## Rollout pixels by true speed", "| >= 3.00 |",
        "### Moving pixels (true speed >= 0.50 px) per task", "| PushCube |", all_tasks.c_str()})
    EXPECT_NE(md.find(part), std::string::npos) << part;
}

}  // namespace
}  // namespace mtp::eval
