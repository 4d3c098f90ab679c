#include <ATen/ATen.h>
#include <gtest/gtest.h>
#include <torch/nn/module.h>
#include <torch/nn/modules/linear.h>
#include <torch/optim/adam.h>

#include <cmath>

#include "policy/networks.h"
#include "policy/samplers.h"

namespace mtp::policy {
namespace {

double F(double s) {
  const double c = std::cos((s + 0.008) / 1.008 * M_PI / 2.0);
  return c * c;
}

TEST(SamplersTest, DdpmScheduleMatchesClosedForm) {
  const auto s = DdpmSchedule::SquaredCosine(100);
  ASSERT_EQ(s.betas.size(), 100u);
  for (int t = 0; t < 99; ++t) {
    EXPECT_NEAR(s.betas[t], 1.0 - F((t + 1) / 100.0) / F(t / 100.0), 1e-12) << t;
    // Uncapped betas telescope: abar_t = f((t + 1) / N) / f(0).
    EXPECT_NEAR(s.alphas_cumprod[t], F((t + 1) / 100.0) / F(0.0), 1e-10) << t;
  }
  EXPECT_DOUBLE_EQ(s.betas[99], 0.999);  // the cap
}

TEST(SamplersTest, OneDdimStepAtEtaZeroByHand) {
  const auto s = DdpmSchedule::SquaredCosine(100);
  const double x = 0.3, eps = 0.2;
  const double at = F(51 / 100.0) / F(0), ap = F(41 / 100.0) / F(0);  // abar_50, abar_40
  const double x0 = (x - std::sqrt(1 - at) * eps) / std::sqrt(at);
  const double expected = std::sqrt(ap) * x0 + std::sqrt(1 - ap) * eps;
  auto xt = at::full({1, 1, 1}, x, at::kDouble);
  auto e = at::full({1, 1, 1}, eps, at::kDouble);
  auto prev = DdimStep(s, e, 50, 40, xt, 0.0, at::Tensor(), true);
  EXPECT_NEAR(prev.item<double>(), expected, 1e-12);
  // Clipping of x0: a large sample clips to x0 = 1.
  auto big = DdimStep(s, e, 50, 40, at::full({1}, 5.0, at::kDouble), 0.0, at::Tensor(), true);
  EXPECT_NEAR(big.item<double>(), std::sqrt(ap) * 1.0 + std::sqrt(1 - ap) * eps, 1e-12);
  EXPECT_EQ(DdimTimesteps(100, 10), (std::vector<int>{90, 80, 70, 60, 50, 40, 30, 20, 10, 0}));
}

TEST(SamplersTest, OneDdpmStepByHand) {
  const auto s = DdpmSchedule::SquaredCosine(100);
  const double x = -0.4, eps = 0.1, z = 0.7;
  const double at = s.alphas_cumprod[30], ap = s.alphas_cumprod[29];
  const double alpha = at / ap, beta = 1 - alpha;
  const double x0 = (x - std::sqrt(1 - at) * eps) / std::sqrt(at);
  const double mean =
      std::sqrt(ap) * beta / (1 - at) * x0 + std::sqrt(alpha) * (1 - ap) / (1 - at) * x;
  const double var = (1 - ap) / (1 - at) * beta;
  auto prev = DdpmStep(s, at::full({1}, eps, at::kDouble), 30, at::full({1}, x, at::kDouble),
                       at::full({1}, z, at::kDouble), true);
  EXPECT_NEAR(prev.item<double>(), mean + std::sqrt(var) * z, 1e-12);
}

TEST(SamplersTest, SamplersAreReproducibleFromTheGenerator) {
  Denoiser zero = [](const at::Tensor& x, const at::Tensor&) { return at::zeros_like(x); };
  const auto s = DdpmSchedule::SquaredCosine(100);
  Generators g1{MakeGenerator(5)}, g2{MakeGenerator(5)}, g3{MakeGenerator(6)};
  auto a = SampleDdim(s, zero, {2, 16, 3}, at::kFloat, 10, 1.0, g1);
  auto b = SampleDdim(s, zero, {2, 16, 3}, at::kFloat, 10, 1.0, g2);
  auto c = SampleDdim(s, zero, {2, 16, 3}, at::kFloat, 10, 1.0, g3);
  EXPECT_TRUE(at::equal(a, b));
  EXPECT_FALSE(at::equal(a, c));
  // A zero velocity field leaves the initial noise unchanged.
  Generators g4{MakeGenerator(9)};
  auto g5 = MakeGenerator(9);
  auto v = SampleFlowEuler(zero, {4, 2}, at::kFloat, 7, 20.0, g4);
  EXPECT_TRUE(at::equal(v, at::randn({4, 2}, g5)));
}

TEST(SamplersTest, PerRowGeneratorsMakeEachRowIndependentOfItsBatch) {
  // Episode b of a batch draws from gens[b] only: row 1 of a batch of three equals the same
  // stream sampled alone, and a different stream beside it changes nothing.
  Denoiser zero = [](const at::Tensor& x, const at::Tensor&) { return at::zeros_like(x); };
  const auto s = DdpmSchedule::SquaredCosine(100);
  Generators batch{MakeGenerator(1), MakeGenerator(2), MakeGenerator(3)};
  Generators other{MakeGenerator(7), MakeGenerator(2), MakeGenerator(8)};
  Generators alone{MakeGenerator(2)};
  auto a = SampleDdpm(s, zero, {3, 16, 4}, at::kFloat, batch);
  auto b = SampleDdpm(s, zero, {3, 16, 4}, at::kFloat, other);
  auto c = SampleDdpm(s, zero, {1, 16, 4}, at::kFloat, alone);
  EXPECT_TRUE(at::equal(a[1], c[0]));
  EXPECT_TRUE(at::equal(a[1], b[1]));
  EXPECT_FALSE(at::equal(a[0], b[0]));
  Generators wrong{MakeGenerator(1), MakeGenerator(2)};
  EXPECT_DEATH(SampleDdpm(s, zero, {3, 16, 4}, at::kFloat, wrong), "generators");
}

// A small MLP denoiser on 2-D points with a sinusoidal time embedding.
class ToyNetImpl : public torch::nn::Module {
 public:
  ToyNetImpl() {
    fc0_ = register_module("fc0", torch::nn::Linear(2 + 32, 128));
    fc1_ = register_module("fc1", torch::nn::Linear(128, 128));
    fc2_ = register_module("fc2", torch::nn::Linear(128, 2));
  }
  at::Tensor forward(const at::Tensor& x, const at::Tensor& t) {
    auto h = at::cat({x, SinusoidalEmbedding(t, 32)}, 1);
    h = at::mish(fc0_->forward(h));
    h = at::mish(fc1_->forward(h));
    return fc2_->forward(h);
  }

 private:
  torch::nn::Linear fc0_{nullptr}, fc1_{nullptr}, fc2_{nullptr};
};
TORCH_MODULE(ToyNet);

// Two separated modes: 30% at (-0.5, -0.5), 70% at (0.5, 0.4), std 0.05.
at::Tensor ToyData(int64_t n, at::Generator& gen) {
  auto pick = at::rand({n, 1}, gen) < 0.3;
  auto centre = at::where(pick, at::tensor({-0.5f, -0.5f}), at::tensor({0.5f, 0.4f}));
  return centre + 0.05 * at::randn({n, 2}, gen);
}

void ExpectTwoModes(const at::Tensor& samples) {
  const auto c0 = at::tensor({-0.5f, -0.5f}), c1 = at::tensor({0.5f, 0.4f});
  auto d0 = (samples - c0).norm(2, 1), d1 = (samples - c1).norm(2, 1);
  auto in0 = d0 < d1;
  const double frac0 = in0.to(at::kFloat).mean().item<double>();
  EXPECT_NEAR(frac0, 0.3, 0.03);  // 10% of the minority mode's share
  auto m0 = samples.index({in0}).mean(0), m1 = samples.index({~in0}).mean(0);
  EXPECT_LT((m0 - c0).norm().item<double>(), 0.1);
  EXPECT_LT((m1 - c1).norm().item<double>(), 0.1);
  // Nearly every sample sits on a mode, not between them.
  const double off = (at::minimum(d0, d1) > 0.25).to(at::kFloat).mean().item<double>();
  EXPECT_LT(off, 0.1);
}

enum class Kind { kDdpm, kFlow };

ToyNet TrainToy(Kind kind) {
  at::manual_seed(0);      // module initialisation only
  at::set_num_threads(1);  // tiny matrices: threading costs more than it saves
  ToyNet net;
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(3e-3));
  auto gen = MakeGenerator(3);
  const auto s = DdpmSchedule::SquaredCosine(100);
  for (int step = 0; step < 1200; ++step) {
    if (step == 700) {  // step decay: a high rate finds the modes, a low one sharpens them
      for (auto& group : opt.param_groups()) {
        static_cast<torch::optim::AdamOptions&>(group.options()).lr(5e-4);
      }
    }
    auto x0 = ToyData(256, gen);
    at::Tensor loss;
    if (kind == Kind::kFlow) {
      auto pair = MakeFlowMatchingPair(x0, 20.0, gen);
      loss = at::mse_loss(net->forward(pair.z_t, pair.time), pair.target);
    } else {
      auto noise = at::randn(x0.sizes(), gen);
      auto t = at::randint(0, 100, {256}, gen, at::kLong);
      loss = at::mse_loss(net->forward(AddNoise(s, x0, noise, t), t.to(at::kFloat)), noise);
    }
    opt.zero_grad();
    loss.backward();
    opt.step();
  }
  return net;
}

TEST(SamplersTest, FlowMatchingLearnsTwoModes) {
  auto net = TrainToy(Kind::kFlow);
  Generators gen{MakeGenerator(11)};
  Denoiser v = [&](const at::Tensor& x, const at::Tensor& t) { return net->forward(x, t); };
  ExpectTwoModes(SampleFlowEuler(v, {3000, 2}, at::kFloat, 16, 20.0, gen));
}

TEST(SamplersTest, DdpmLearnsTwoModes) {
  auto net = TrainToy(Kind::kDdpm);
  Generators gen{MakeGenerator(12)};
  Denoiser eps = [&](const at::Tensor& x, const at::Tensor& t) { return net->forward(x, t); };
  const auto s = DdpmSchedule::SquaredCosine(100);
  ExpectTwoModes(SampleDdpm(s, eps, {3000, 2}, at::kFloat, gen));
  Generators gen2{MakeGenerator(13)};
  ExpectTwoModes(SampleDdim(s, eps, {3000, 2}, at::kFloat, 10, 0.0, gen2));
}

}  // namespace
}  // namespace mtp::policy
