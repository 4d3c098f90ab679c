// Flat parameter buffers: every parameter a view of one buffer, gradients accumulated into a
// second, and the trainer's step on them equal to the same step written per parameter tensor.
#include "policy/flat_params.h"

#include <ATen/ATen.h>
#include <gtest/gtest.h>
#include <torch/nn/modules/linear.h>
#include <torch/optim/adamw.h>
#include <torch/types.h>

#include <torch/nn/utils/clip_grad.h>

#include <cstdio>

#include "policy/checkpoint.h"
#include "policy/registry.h"
#include "policy/samplers.h"
#include "policy/trainer.h"
#include "tests/policy/synthetic.h"
#include "tests/temp_dir.h"

namespace mtp::policy {
namespace {
using synthetic::MakeDataset;
using synthetic::TinyConfig;

TEST(FlatParameters, ParametersAndGradientsAreViewsOfTwoBuffers) {
  torch::manual_seed(3);
  torch::nn::Linear net(3, 2);
  auto params = net->parameters();
  const at::Tensor w = params[0].detach().clone(), b = params[1].detach().clone();
  FlatParameters flat = Flatten(params);
  EXPECT_EQ(flat.numel(), 3 * 2 + 2);
  EXPECT_TRUE(IsFlatView(net->parameters(), flat));
  EXPECT_TRUE(at::equal(net->weight, w));  // values kept
  EXPECT_TRUE(at::equal(net->bias, b));
  // Backward accumulates into the flat gradient buffer.
  const auto x = at::ones({4, 3});
  net(x).sum().backward();
  EXPECT_TRUE(at::allclose(flat.grads.narrow(0, 6, 2), at::full({2}, 4.0)));
  EXPECT_TRUE(at::allclose(flat.grads.narrow(0, 0, 6), at::full({6}, 4.0)));
  // Writing the buffer writes the parameters.
  {
    torch::NoGradGuard no_grad;
    flat.values.fill_(0.5);
  }
  EXPECT_TRUE(at::equal(net->weight, at::full({2, 3}, 0.5)));
}

// Three steps of TrainingStep against the pre-flat per-parameter loop (AdamW over every
// parameter, clip_grad_norm_, an EMA loop) on identical weights and batches: the same weights
// up to float rounding (the clipping norm sums in another order, and Adam's division by the
// root of the second moment amplifies the rounding of gradients near 0: 2.5e-6 on an ACT bias
// that moved 4e-6 in the 3 steps; weights are of order 0.1).
TEST(FlatParameters, TrainingStepEqualsThePerParameterStep) {
  for (const std::string name : {"fp", "act"}) {
    PolicyConfig c = TinyConfig(name);
    c.train.grad_clip_norm = 0.5;  // clipping active
    c.act.dropout = 0.0;           // dropout draws the global generator: the two runs would differ
    const auto ds = MakeDataset(2, 12);
    ResolveDims(ds, &c);
    const TrainingData data(ds, c);
    auto a = MakePolicy(c, at::kCPU), a_ema = MakePolicy(c, at::kCPU);
    auto b = MakePolicy(c, at::kCPU), b_ema = MakePolicy(c, at::kCPU);
    for (Policy* p : {a.get(), a_ema.get(), b.get(), b_ema.get()})
      p->set_normalizer(data.FitNormalizer());
    TrainingStep flat(a.get(), a_ema.get(), c.train);
    auto params = b->network().parameters(), ema_params = b_ema->network().parameters();
    torch::optim::AdamW opt(params, torch::optim::AdamWOptions(c.train.lr)
                                        .betas({c.train.beta1, c.train.beta2})
                                        .weight_decay(c.train.weight_decay));
    at::Generator ga = MakeGenerator(5), gb = MakeGenerator(5);
    for (int64_t step = 0; step < 3; ++step) {
      const Batch batch = data.RandomBatch(42, step, 4);
      const auto r = flat.Run(batch, step, ga);
      b->network().train();
      auto out = b->ComputeLoss(batch, gb);
      EXPECT_NEAR(r.loss, out.metrics.at("loss"), 1e-5) << name << " step " << step;
      opt.zero_grad();
      out.loss.backward();
      const double norm = torch::nn::utils::clip_grad_norm_(params, c.train.grad_clip_norm);
      EXPECT_NEAR(r.grad_norm, norm, 1e-4 * norm) << name;
      for (auto& g : opt.param_groups())
        static_cast<torch::optim::AdamWOptions&>(g.options()).lr(LearningRate(c.train, step));
      opt.step();
      torch::NoGradGuard no_grad;
      const double decay = EmaDecay(c.train, step);
      for (size_t i = 0; i < params.size(); ++i)
        ema_params[i].mul_(decay).add_(params[i].detach(), 1.0 - decay);
    }
    const auto pa = a->network().parameters(), ea = a_ema->network().parameters();
    ASSERT_EQ(pa.size(), params.size());
    for (size_t i = 0; i < pa.size(); ++i) {
      EXPECT_TRUE(at::allclose(pa[i], params[i], 1e-4, 1e-5))
          << name << " parameter " << i << " of " << pa.size() << " " << pa[i].sizes()
          << " max diff " << (pa[i] - params[i]).abs().max().item<float>() << " moved "
          << (params[i] - a_ema->network().parameters()[i]).abs().max().item<float>();
      EXPECT_TRUE(at::allclose(ea[i], ema_params[i], 1e-4, 1e-5)) << name << " ema " << i;
    }
    EXPECT_FALSE(at::equal(pa[0], a_ema->network().parameters()[0]));  // it trained
  }
}

// A checkpoint whose AdamW state was written per parameter tensor (before the flat buffers)
// resumes into the flat optimiser: its moments concatenated in parameter order.
TEST(FlatParameters, APerParameterOptimiserStateResumesIntoTheFlatOne) {
  PolicyConfig c = TinyConfig("fp");
  const auto ds = MakeDataset(2, 12);
  ResolveDims(ds, &c);
  const TrainingData data(ds, c);
  auto a = MakePolicy(c, at::kCPU);
  a->set_normalizer(data.FitNormalizer());
  auto params = a->network().parameters();
  torch::optim::AdamW opt(params, torch::optim::AdamWOptions(1e-3));
  at::Generator gen = MakeGenerator(5);
  for (int64_t step = 0; step < 2; ++step) {
    auto out = a->ComputeLoss(data.RandomBatch(42, step, 4), gen);
    opt.zero_grad();
    out.loss.backward();
    opt.step();
  }
  const test::TempDir tmp("flat_params");
  const std::string path = tmp.Path("per_param_state.ckpt");
  SaveCheckpoint(path, {c, 2, 42}, *a, nullptr, &opt, &gen);
  std::vector<at::Tensor> m;
  for (const auto& p : params) {
    const auto& st = static_cast<const torch::optim::AdamWParamState&>(
        *opt.state().at(c10::guts::to_string(p.unsafeGetTensorImpl())));
    m.push_back(st.exp_avg().reshape({-1}));
  }
  auto b = MakePolicy(c, at::kCPU), b_ema = MakePolicy(c, at::kCPU);
  b->set_normalizer(data.FitNormalizer());
  b_ema->set_normalizer(data.FitNormalizer());
  TrainingStep flat(b.get(), b_ema.get(), c.train);
  RestoreOptimizerState(path, &flat.optimizer());
  auto& group = flat.optimizer().param_groups().at(0);
  const at::Tensor& fp = group.params().at(0);
  const auto& st = static_cast<const torch::optim::AdamWParamState&>(
      *flat.optimizer().state().at(c10::guts::to_string(fp.unsafeGetTensorImpl())));
  EXPECT_EQ(st.step(), 2);
  EXPECT_TRUE(at::equal(st.exp_avg(), at::cat(m)));
}

}  // namespace
}  // namespace mtp::policy
