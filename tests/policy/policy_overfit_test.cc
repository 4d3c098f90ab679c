// DP and FP overfit one synthetic demonstration: the loss drops 10x and the predicted chunks
// (EMA weights, loaded back from the checkpoint) match the demonstration.
#include <gtest/gtest.h>

#include "common/error.h"
#include "policy/checkpoint.h"
#include "tests/policy/synthetic.h"

namespace mtp::policy {
namespace {
using namespace synthetic;  // NOLINT
using OverfitTest = TempDirTest;

TEST_F(OverfitTest, DpAndFpOverfitOneDemonstration) {
  auto ds = MakeDataset(1, 24);
  for (const std::string name : {"dp", "fp"}) {
    SCOPED_TRACE(name);
    auto c = TinyConfig(name);
    // Per-step cost is op overhead here, so a large batch is nearly free and converges faster.
    // DP first memorises the chunks unconditionally and only later ties them to the observation,
    // so it needs more steps than FP to reproduce the right chunk.
    c.train.iterations = name == "dp" ? 700 : 500;
    c.train.batch_size = 64;
    c.train.lr = 3e-3;
    c.train.warmup_steps = 20;
    c.train.log_every = 20;
    const auto summary = Train(c, ds, Options(name + ".ckpt"));
    EXPECT_GT(summary.first_loss, 10.0 * summary.last_loss)
        << summary.first_loss << " -> " << summary.last_loss;
    auto policy = LoadPolicy(Path(name + ".ckpt"), at::kCPU);
    ResolveDims(ds, &c);
    TrainingData data(ds, c);
    const double err = ChunkError(*policy, ds, data);
    std::printf("%s: loss %.4f -> %.4f, chunk error %.4f\n", name.c_str(), summary.first_loss,
                summary.last_loss, err);
    EXPECT_LT(err, 0.1);
    // The run recorded its expanded config and its loss log.
    const auto cfg = ConfigFromYamlText(ReadAll(Path(name + ".ckpt.config.yaml")), "config");
    EXPECT_EQ(cfg.action_dim, kA);
    EXPECT_EQ(cfg.train.iterations, c.train.iterations);
    EXPECT_NE(ReadAll(Path(name + ".ckpt.log.csv")).find(Msg("\n", c.train.iterations, ",")), std::string::npos);
  }
}

}  // namespace
}  // namespace mtp::policy
