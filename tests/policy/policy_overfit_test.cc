// DP and FP overfit one synthetic demonstration: the loss drops 10x and the predicted chunks
// (EMA weights, loaded back from the checkpoint) match the demonstration.
#include <gtest/gtest.h>

#include "common/config_fields.h"
#include "common/error.h"
#include "policy/checkpoint.h"
#include "tests/policy/synthetic.h"

namespace mtp::policy {
namespace {
using namespace synthetic;  // NOLINT
using OverfitTest = TempDirTest;

// DP first memorises the chunks unconditionally and only later ties them to the observation, so it
// gets more steps than FP to reproduce the right chunk.
void OverfitOneDemonstration(const std::string& name, int iterations, const TempDirTest& dir) {
  const auto c =
      ExpectOverfitsOneDemonstration(TinyConfig(name), iterations, 3e-3, dir, name + ".ckpt");
  // The run recorded its config and its loss log.
  const auto cfg =
      FromYamlText<PolicyConfig>(ReadAll(dir.Path(name + ".ckpt.config.yaml")), "config");
  EXPECT_EQ(cfg.action_dim, kA);
  EXPECT_EQ(cfg.train.iterations, c.train.iterations);
  EXPECT_NE(ReadAll(dir.Path(name + ".ckpt.log.csv")).find(Msg("\n", iterations, ",")),
            std::string::npos);
}

TEST_F(OverfitTest, DpOverfitsOneDemonstration) { OverfitOneDemonstration("dp", 600, *this); }
TEST_F(OverfitTest, FpOverfitsOneDemonstration) { OverfitOneDemonstration("fp", 450, *this); }

}  // namespace
}  // namespace mtp::policy
