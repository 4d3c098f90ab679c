// The flow-accuracy suite as a library (what `mtpbench flow-accuracy` runs): synthetic pairs
// only, so no renderer is needed; the result holds one score per method and pair, an exact
// translation is recovered, and the report has its sections and one row per motion.
#include "bench/eval/flow_accuracy.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/error.h"
#include "flow/synthetic.h"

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

}  // namespace
}  // namespace mtp::eval
