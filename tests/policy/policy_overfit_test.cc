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
  auto ds = MakeDataset(1, 24);
  {
    auto c = TinyConfig(name);
    c.train.iterations = iterations;
    c.train.batch_size = 32;
    c.train.lr = 3e-3;
    c.train.warmup_steps = 20;
    c.train.log_every = 20;
    const auto summary = Train(c, ds, dir.Options(name + ".ckpt"));
    EXPECT_GT(summary.first_loss, 10.0 * summary.last_loss)
        << summary.first_loss << " -> " << summary.last_loss;
    auto policy = LoadPolicy(dir.Path(name + ".ckpt"), at::kCPU);
    ResolveDims(ds, &c);
    TrainingData data(ds, c);
    const double err = ChunkError(*policy, ds, data);
    std::printf("%s: loss %.4f -> %.4f, chunk error %.4f\n", name.c_str(), summary.first_loss,
                summary.last_loss, err);
    EXPECT_LT(err, 0.1);
    // The run recorded its expanded config and its loss log.
    const auto cfg =
        FromYamlText<PolicyConfig>(ReadAll(dir.Path(name + ".ckpt.config.yaml")), "config");
    EXPECT_EQ(cfg.action_dim, kA);
    EXPECT_EQ(cfg.train.iterations, c.train.iterations);
    EXPECT_NE(ReadAll(dir.Path(name + ".ckpt.log.csv")).find(Msg("\n", iterations, ",")),
              std::string::npos);
  }
}

TEST_F(OverfitTest, DpOverfitsOneDemonstration) { OverfitOneDemonstration("dp", 600, *this); }
TEST_F(OverfitTest, FpOverfitsOneDemonstration) { OverfitOneDemonstration("fp", 450, *this); }

}  // namespace
}  // namespace mtp::policy
