// State scaling: min-max per dimension against one scale per part of the agent state (the reset
// noise of a joint and the constant TCP orientation stay small), and the training-state noise.
#include <ATen/ATen.h>
#include <gtest/gtest.h>

#include "policy/data.h"
#include "tasks/dataset.h"

namespace mtp::policy {
namespace {

// 3 rows of a 25-value agent state: arm joint 0 moves 1 rad, arm joint 6 only 0.02 (reset noise),
// finger 0 opens 0.04 m, TCP x moves 0.2 m and z 0.05 m, the quaternion's x component 0.01.
at::Tensor AgentStates() {
  auto s = at::zeros({3, 25});
  for (int r = 0; r < 3; ++r) {
    s[r][0] = 0.5 * r;            // arm_qpos[0]: 0 .. 1
    s[r][6] = 0.78 + 0.01 * r;    // arm_qpos[6]: 0.78 .. 0.80
    s[r][7] = 0.02 * r;           // finger 0: 0 .. 0.04
    s[r][18] = 0.1 * r;           // tcp x: 0 .. 0.2
    s[r][20] = 0.02 + 0.025 * r;  // tcp z: 0.02 .. 0.07
    s[r][21] = 0.0;               // quaternion w (constant)
    s[r][22] = 1.0 - 0.005 * r;   // quaternion x: 0.99 .. 1.0
  }
  return s;
}

TEST(StateScaling, AgentStateLayoutCoversEveryValueOnce) {
  for (int dim : {25, 28}) {
    int next = 0;
    for (const auto& g : tasks::AgentStateGroups(dim)) {
      EXPECT_EQ(g.begin, next) << g.name;
      next += g.size;
    }
    EXPECT_EQ(next, dim);
  }
  EXPECT_TRUE(tasks::AgentStateGroups(5).empty());
}

TEST(StateScaling, MinMaxStretchesEveryDimension) {
  const auto s = AgentStates();
  const auto n = MinMaxNormalizer::Fit(s, at::zeros({2, 1}), "minmax");
  const auto y = n.NormalizeState(s);
  for (int d : {0, 6, 7, 18, 20}) {
    EXPECT_NEAR(y[0][d].item<float>(), -1.0, 1e-4) << d;
    EXPECT_NEAR(y[2][d].item<float>(), 1.0, 1e-4) << d;
  }
  // The quaternion's 0.01 becomes the full range too (it falls with the row).
  EXPECT_NEAR(y[0][22].item<float>(), 1.0, 1e-3);
  EXPECT_NEAR(y[2][22].item<float>(), -1.0, 1e-3);
}

TEST(StateScaling, GroupedScalesEachPartByItsWidestRange) {
  const auto s = AgentStates();
  const auto n = MinMaxNormalizer::Fit(s, at::zeros({2, 1}), "grouped");
  const auto y = n.NormalizeState(s);
  const auto half = n.StateHalfRange();
  // The arm joints share joint 0's 1 rad: joint 6 spans 0.02 / 1 x 2 = 0.04, centred.
  EXPECT_NEAR(y[0][0].item<float>(), -1.0, 1e-5);
  EXPECT_NEAR(y[2][0].item<float>(), 1.0, 1e-5);
  EXPECT_NEAR(y[0][6].item<float>(), -0.02, 1e-5);
  EXPECT_NEAR(y[2][6].item<float>(), 0.02, 1e-5);
  EXPECT_NEAR(half[6].item<float>(), 0.5, 1e-6);
  // The fingers are a part of their own: the 0.04 m opening keeps the full range.
  EXPECT_NEAR(y[0][7].item<float>(), -1.0, 1e-4);
  EXPECT_NEAR(y[2][7].item<float>(), 1.0, 1e-4);
  // TCP position: z's 0.05 m against x's 0.2 m.
  EXPECT_NEAR(y[2][18].item<float>(), 1.0, 1e-5);
  EXPECT_NEAR(y[2][20].item<float>() - y[0][20].item<float>(), 0.5, 1e-5);
  // The quaternion's span is 2 whatever the data: its 0.01 stays 0.01.
  EXPECT_NEAR(y[0][22].item<float>() - y[2][22].item<float>(), 0.01, 1e-5);
  EXPECT_NEAR(half[21].item<float>(), 1.0, 1e-6);
  // A constant part (the velocities here) is centred only.
  EXPECT_NEAR(half[9].item<float>(), 1.0, 1e-6);
  // A state of another length is per dimension, as minmax.
  const auto other = at::tensor({0.0f, 5.0f, 2.0f, 6.0f}).reshape({2, 2});
  EXPECT_TRUE(
      at::allclose(MinMaxNormalizer::Fit(other, at::zeros({2, 1}), "grouped").NormalizeState(other),
                   at::tensor({-1.0f, -1.0f, 1.0f, 1.0f}).reshape({2, 2})));
}

TEST(StateScaling, TrainingNoiseIsSigmaInNormalisedUnitsAndSeededByStep) {
  const auto n = MinMaxNormalizer::Fit(AgentStates(), at::zeros({2, 1}), "grouped");
  auto a = at::zeros({4000, 2, 25});
  auto b = a.clone(), c = a.clone();
  AddStateNoise(n, 0.1, 42, 7, &a);
  AddStateNoise(n, 0.1, 42, 7, &b);
  AddStateNoise(n, 0.1, 42, 8, &c);
  EXPECT_TRUE(at::equal(a, b));
  EXPECT_FALSE(at::equal(a, c));
  // In normalised units the noise is N(0, 0.1) on every dimension: joint 6 (half range 0.5 rad)
  // and the quaternion (1) alike.
  const auto y = (a / n.StateHalfRange()).reshape({-1, 25});
  for (int d : {0, 6, 7, 21}) {
    EXPECT_NEAR(y.select(1, d).std().item<float>(), 0.1, 0.004) << d;
    EXPECT_NEAR(y.select(1, d).mean().item<float>(), 0.0, 0.006) << d;
  }
  EXPECT_NEAR(a.select(2, 6).std().item<float>(), 0.05, 0.002);
}

}  // namespace
}  // namespace mtp::policy
