// OpProfile: FLOPs of matrix products and convolutions against hand formulas, forward and backward;
// stages and passes from MTP_STAGE scopes and autograd's sequence numbers.
#include "policy/op_profile.h"

#include <gtest/gtest.h>

#include <torch/torch.h>
#include <chrono>

namespace mtp::policy {
namespace {

using Stages = std::map<std::pair<std::string, Pass>, StageCost>;

double FlopOf(const Stages& s, const std::string& stage, Pass pass) {
  const auto it = s.find({stage, pass});
  return it == s.end() ? 0.0 : it->second.flop;
}

TEST(OpProfileTest, LinearForwardAndBackwardCountTwoMultiplyAddsPerWeightUse) {
  torch::manual_seed(0);
  torch::nn::Linear fc(24, 40);
  const int64_t b = 16;
  auto x = torch::randn({b, 24});
  OpProfile profile;
  const auto t0 = std::chrono::steady_clock::now();
  {
    MTP_STAGE("fc");
    auto y = fc(x);
    y.sum().backward();
  }
  const double wall_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  const Stages s = profile.Stages();
  // y = x W^T + b: 2 B in out; backward: only the weight's gradient (x needs none).
  EXPECT_DOUBLE_EQ(FlopOf(s, "fc", Pass::kForward), 2.0 * b * 24 * 40);
  EXPECT_DOUBLE_EQ(FlopOf(s, "fc", Pass::kBackward), 2.0 * b * 24 * 40);
  EXPECT_GT(s.at({"fc", Pass::kForward}).ops, 0);
  // Time is charged once: the stage's forward and backward together within the block's wall.
  EXPECT_LE(s.at({"fc", Pass::kForward}).ms + s.at({"fc", Pass::kBackward}).ms, wall_ms);
}

TEST(OpProfileTest, StridedPaddedConvolutionCountsItsOutputAndTheGradientsAsked) {
  torch::manual_seed(0);
  // 3 -> 8 channels, 3x3, stride 2, padding 1 on 17x17: output 9x9.
  torch::nn::Conv2d conv(torch::nn::Conv2dOptions(3, 8, 3).stride(2).padding(1).bias(false));
  const double forward = 2.0 * 4 * 8 * 3 * 9 * (9 * 9);
  for (const bool input_grad : {false, true}) {
    auto x = torch::randn({4, 3, 17, 17}).requires_grad_(input_grad);
    OpProfile profile;
    {
      MTP_STAGE("conv");
      conv(x).sum().backward();
    }
    const Stages s = profile.Stages();
    EXPECT_DOUBLE_EQ(FlopOf(s, "conv", Pass::kForward), forward);
    // The weight's gradient always; the input's only when it requires one.
    EXPECT_DOUBLE_EQ(FlopOf(s, "conv", Pass::kBackward), forward * (input_grad ? 2 : 1))
        << "input_grad " << input_grad;
  }
}

TEST(OpProfileTest, OneDimensionalConvolutionAndBatchedProducts) {
  torch::manual_seed(0);
  // Conv1d 6 -> 10, kernel 5, padding 2 on length 16 (output 16), no gradient.
  torch::nn::Conv1d conv(torch::nn::Conv1dOptions(6, 10, 5).padding(2));
  auto a = torch::randn({3, 7, 11}), b = torch::randn({3, 11, 5});
  torch::NoGradGuard no_grad;
  OpProfile profile;
  {
    MTP_STAGE("conv1d");
    conv(torch::randn({2, 6, 16}));
  }
  {
    MTP_STAGE("bmm");
    at::bmm(a, b);
  }
  const Stages s = profile.Stages();
  EXPECT_DOUBLE_EQ(FlopOf(s, "conv1d", Pass::kForward), 2.0 * 2 * 10 * 6 * 5 * 16);
  EXPECT_DOUBLE_EQ(FlopOf(s, "bmm", Pass::kForward), 2.0 * 3 * 7 * 11 * 5);
}

TEST(OpProfileTest, BackwardOpsBelongToTheStageTheirForwardRanIn) {
  torch::manual_seed(0);
  torch::nn::Linear first(8, 8), second(8, 4);
  auto x = torch::randn({5, 8});
  OpProfile profile;
  at::Tensor h, y;
  {
    MTP_STAGE("first");
    h = first(x);
  }
  {
    MTP_STAGE("second");
    y = second(h);
  }
  y.sum().backward();  // outside every scope: its ops still go to their forward's stage
  const Stages s = profile.Stages();
  // second: weight and input gradients; first: the weight's only (x needs none).
  EXPECT_DOUBLE_EQ(FlopOf(s, "second", Pass::kBackward), 2 * (2.0 * 5 * 8 * 4));
  EXPECT_DOUBLE_EQ(FlopOf(s, "first", Pass::kBackward), 2.0 * 5 * 8 * 8);
  // The per-op view sums to the same arithmetic.
  double op_flop = 0.0;
  for (const auto& [name, cost] : profile.Ops()) op_flop += cost.flop;
  double stage_flop = 0.0;
  for (const auto& [key, cost] : s) stage_flop += cost.flop;
  EXPECT_DOUBLE_EQ(op_flop, stage_flop);
  profile.Reset();
  EXPECT_TRUE(profile.Stages().empty());
}

TEST(OpProfileTest, OtherOpsHaveNoFlops) {
  auto x = torch::randn({4, 4});
  const std::vector<c10::IValue> in_v = {x, x};
  const c10::ArrayRef<const c10::IValue> in(in_v.data(), in_v.size());
  EXPECT_EQ(OpFlops("aten::add", in), 0.0);
  EXPECT_EQ(OpFlops("aten::mm", in), 2.0 * 4 * 4 * 4);
  const std::vector<c10::IValue> bad_v = {x, c10::IValue(3)};
  const c10::ArrayRef<const c10::IValue> bad(bad_v.data(), bad_v.size());
  EXPECT_EQ(OpFlops("aten::mm", bad), 0.0);
}

}  // namespace
}  // namespace mtp::policy
