// The inference-latency remedies change the speed, not the actions: the per-chunk FiLM
// projections (unet.cache_global_film) and the autograd guard (InferenceGuard).
#include <ATen/ATen.h>
#include <ATen/Parallel.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "common/error.h"
#include "policy/action_head.h"
#include "policy/inference_guard.h"
#include "policy/networks.h"
#include "policy/registry.h"
#include "policy/unet/unet_net.h"
#include "tests/policy/synthetic.h"

namespace mtp::policy {
namespace {

using synthetic::RandomWindow;
using synthetic::UnitNormalizer;

PolicyConfig QuickConfig(const std::string& policy, const std::string& overrides = "") {
  ConfigLayers layers;
  layers.policy = policy;
  layers.preset = "quick";
  layers.overrides_yaml = "{action_dim: 4, state_dim: 5" + overrides + "}";
  return BuildConfig(layers);
}

// The chunk of `c` with a fresh policy (weights from train.seed) on a fixed window and noise.
at::Tensor Chunk(const PolicyConfig& c, int64_t b) {
  auto policy = MakePolicy(c, at::kCPU);
  policy->set_normalizer(UnitNormalizer(c));
  Generators gens;
  for (int64_t i = 0; i < b; ++i) gens.push_back(MakeGenerator(100 + i));
  return policy->PredictChunk(RandomWindow(c, b, 7), gens);
}

// Restores the process-wide guard when a test ends.
struct GuardRestore {
  InferenceGuard saved = GetInferenceGuard();
  ~GuardRestore() { SetInferenceGuard(saved); }
};

double MaxAbsDiff(const at::Tensor& a, const at::Tensor& b) {
  return (a - b).abs().max().item<double>();
}

TEST(UnetFilmCacheTest, PreparedConditionEqualsThePerStepProjection) {
  at::manual_seed(3);
  UnetConfig u;
  u.down_dims = {16, 32, 64};
  u.time_embed_dim = 16;
  const int a = 4, g = 21, b = 3;
  ConditionalUnet1D unet(a, g, u);
  at::NoGradGuard no_grad;
  auto gen = MakeGenerator(5);
  auto x = at::randn({b, 16, a}, gen);
  auto cond = at::randn({b, g}, gen);
  const auto prepared = unet->PrepareCondition(cond);
  EXPECT_EQ(prepared.film_global.size(0), b);
  EXPECT_EQ(prepared.time_weight.size(0), u.time_embed_dim);
  EXPECT_EQ(prepared.time_weight.size(1), prepared.film_global.size(1));
  // One time per row and a shared scalar time, as the samplers and the training loss call it.
  for (const auto& t : {at::tensor({3.0f, 40.0f, 97.0f}), at::full({b}, 12.5f)}) {
    const auto reference = unet->forward(x, t, cond);
    const auto cached = unet->ForwardPrepared(x, t, prepared);
    EXPECT_LT(MaxAbsDiff(cached, reference), 1e-5);
    // The prepared half belongs to its own condition: another one gives another output.
    const auto other = unet->ForwardPrepared(x, t, unet->PrepareCondition(cond.flip(0)));
    EXPECT_GT(MaxAbsDiff(other, reference), 1e-3);
  }
}

TEST(UnetFilmCacheTest, ChunksWithAndWithoutTheCacheAgree) {
  at::set_num_threads(1);
  struct Case {
    std::string policy, overrides;
  };
  // DP with DDPM 100 and DDIM 10, FP (10 Euler steps), MTP with both heads.
  const std::vector<Case> cases = {{"dp", ""},
                                   {"dp", ", diffusion: {sampler: ddim, ddim_steps: 10}"},
                                   {"fp", ""},
                                   {"mtp", ""},
                                   {"dp_two_stream", ""}};
  for (const auto& k : cases) {
    SCOPED_TRACE(k.policy + k.overrides);
    auto on = QuickConfig(k.policy, k.overrides + ", unet: {cache_global_film: true}");
    auto off = QuickConfig(k.policy, k.overrides + ", unet: {cache_global_film: false}");
    ASSERT_TRUE(on.unet.cache_global_film);
    ASSERT_FALSE(off.unet.cache_global_film);
    const auto a = Chunk(on, 2), b = Chunk(off, 2);
    ASSERT_EQ(a.sizes(), b.sizes());
    EXPECT_LT(MaxAbsDiff(a, b), 1e-5);
    // Not a constant chunk: the noise draws matter, so the comparison above compares samples.
    EXPECT_GT(MaxAbsDiff(a.select(0, 0), a.select(0, 1)), 1e-3);
  }
}

TEST(InferenceGuardTest, BothGuardsGiveTheSameChunkAsAnOrdinaryTensor) {
  at::set_num_threads(1);
  GuardRestore restore;
  for (const std::string name : {"dp", "fp", "act", "mtp"}) {
    SCOPED_TRACE(name);
    const auto c = QuickConfig(name, ", flow_matching: {n_steps: 3}, diffusion: {sampler: ddim}");
    SetInferenceGuard(InferenceGuard::kNoGrad);
    const auto no_grad = Chunk(c, 2);
    SetInferenceGuard(InferenceGuard::kInferenceMode);
    auto inference = Chunk(c, 2);
    EXPECT_TRUE(at::equal(no_grad, inference));
    // Callers may modify the actions in place outside any guard.
    EXPECT_FALSE(inference.is_inference());
    EXPECT_FALSE(inference.requires_grad());
    inference.add_(1.0);
    EXPECT_TRUE(at::equal(inference, no_grad + 1.0));
  }
}

// MTP's closed loop keeps encoded flow features between steps (Observe); under either guard the
// actions are the same.
TEST(InferenceGuardTest, MtpClosedLoopIsTheSameUnderBothGuards) {
  at::set_num_threads(1);
  GuardRestore restore;
  const auto c = QuickConfig("mtp", ", flow_matching: {n_steps: 2}");
  std::vector<at::Tensor> actions[2];
  for (int g = 0; g < 2; ++g) {
    SetInferenceGuard(g == 0 ? InferenceGuard::kNoGrad : InferenceGuard::kInferenceMode);
    auto policy = MakePolicy(c, at::kCPU);
    policy->set_normalizer(UnitNormalizer(c));
    policy->Reset(1);
    auto gen = MakeGenerator(9);
    auto frames = MakeGenerator(4);
    for (int step = 0; step < 2 * c.obs.act_horizon + 1; ++step) {
      Observation obs{at::randint(0, 256, {64, 64, 3}, frames, at::kByte),
                      at::randn({c.state_dim}, frames),
                      {}};
      actions[g].push_back(policy->SelectAction(obs, gen));
    }
    EXPECT_EQ(policy->chunks_predicted(), 3);
  }
  for (size_t i = 0; i < actions[0].size(); ++i) {
    EXPECT_TRUE(at::equal(actions[0][i], actions[1][i])) << "step " << i;
  }
}

TEST(InferenceGuardTest, NamesRoundTripAndAnUnknownOneIsAnInputError) {
  for (auto g : {InferenceGuard::kNoGrad, InferenceGuard::kInferenceMode}) {
    EXPECT_EQ(ParseInferenceGuard(InferenceGuardName(g)), g);
  }
  EXPECT_THROW(ParseInferenceGuard("fast"), InputError);
}

}  // namespace
}  // namespace mtp::policy
