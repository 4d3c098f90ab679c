#include "policy/samplers.h"

#include <ATen/ATen.h>
#include <ATen/CPUGeneratorImpl.h>
#include <c10/core/GradMode.h>

#include <algorithm>
#include <cmath>

#include "common/error.h"

namespace mtp::policy {

at::Generator MakeGenerator(uint64_t seed) { return at::detail::createCPUGenerator(seed); }

at::Tensor NoiseLike(const at::Tensor& like, at::Generator& gen) {
  auto noise = at::randn(like.sizes(), gen, at::TensorOptions().dtype(at::kFloat));
  return noise.to(like.device(), like.scalar_type());
}

at::Tensor NoiseLike(const at::Tensor& like, Generators& gens) {
  MTP_CHECK(!gens.empty(), "no generator");
  if (gens.size() == 1) return NoiseLike(like, gens[0]);
  MTP_CHECK(like.dim() >= 1 && like.size(0) == static_cast<int64_t>(gens.size()), "batch of ",
            like.size(0), " rows with ", gens.size(), " generators");
  auto row = like.sizes().vec();
  row[0] = 1;
  std::vector<at::Tensor> rows;
  rows.reserve(gens.size());
  for (auto& g : gens) rows.push_back(at::randn(row, g, at::TensorOptions().dtype(at::kFloat)));
  return at::cat(rows).to(like.device(), like.scalar_type());
}

DdpmSchedule DdpmSchedule::SquaredCosine(int steps, double max_beta) {
  MTP_CHECK(steps >= 1, "DDPM needs >= 1 step");
  auto alpha_bar = [](double s) {
    const double c = std::cos((s + 0.008) / 1.008 * M_PI / 2.0);
    return c * c;
  };
  DdpmSchedule s;
  s.steps = steps;
  double cumprod = 1.0;
  for (int i = 0; i < steps; ++i) {
    const double beta = std::min(
        1.0 - alpha_bar((i + 1.0) / steps) / alpha_bar(static_cast<double>(i) / steps), max_beta);
    s.betas.push_back(beta);
    s.alphas.push_back(1.0 - beta);
    cumprod *= 1.0 - beta;
    s.alphas_cumprod.push_back(cumprod);
  }
  return s;
}

at::Tensor AddNoise(const DdpmSchedule& schedule, const at::Tensor& x0, const at::Tensor& noise,
                    const at::Tensor& t) {
  auto acp = at::tensor(schedule.alphas_cumprod, at::TensorOptions().dtype(at::kDouble))
                 .index_select(0, t.to(at::kCPU, at::kLong))
                 .to(x0.device(), x0.scalar_type());
  std::vector<int64_t> shape(x0.dim(), 1);
  shape[0] = x0.size(0);
  acp = acp.reshape(shape);
  return acp.sqrt() * x0 + (1.0 - acp).sqrt() * noise;
}

at::Tensor DdpmStep(const DdpmSchedule& schedule, const at::Tensor& eps, int t, const at::Tensor& x,
                    const at::Tensor& noise, bool clip_sample) {
  MTP_CHECK(t >= 0 && t < schedule.steps, "DDPM step ", t, " out of range");
  const double abar_t = schedule.alphas_cumprod[t];
  const double abar_prev = t > 0 ? schedule.alphas_cumprod[t - 1] : 1.0;
  const double beta_prod_t = 1.0 - abar_t, beta_prod_prev = 1.0 - abar_prev;
  const double alpha_t = abar_t / abar_prev, beta_t = 1.0 - alpha_t;
  auto x0 = (x - std::sqrt(beta_prod_t) * eps) / std::sqrt(abar_t);
  if (clip_sample) x0 = x0.clamp(-1.0, 1.0);
  const double c0 = std::sqrt(abar_prev) * beta_t / beta_prod_t;
  const double ct = std::sqrt(alpha_t) * beta_prod_prev / beta_prod_t;
  auto prev = c0 * x0 + ct * x;
  if (t > 0) {
    const double variance = std::max(beta_prod_prev / beta_prod_t * beta_t, 1e-20);
    prev = prev + std::sqrt(variance) * noise;
  }
  return prev;
}

at::Tensor DdimStep(const DdpmSchedule& schedule, const at::Tensor& eps, int t, int prev_t,
                    const at::Tensor& x, double eta, const at::Tensor& noise, bool clip_sample) {
  MTP_CHECK(t >= 0 && t < schedule.steps && prev_t < t, "DDIM step ", t, " -> ", prev_t);
  const double abar_t = schedule.alphas_cumprod[t];
  const double abar_prev = prev_t >= 0 ? schedule.alphas_cumprod[prev_t] : 1.0;
  const double beta_prod_t = 1.0 - abar_t, beta_prod_prev = 1.0 - abar_prev;
  auto x0 = (x - std::sqrt(beta_prod_t) * eps) / std::sqrt(abar_t);
  if (clip_sample) x0 = x0.clamp(-1.0, 1.0);
  const double variance = beta_prod_prev / beta_prod_t * (1.0 - abar_t / abar_prev);
  const double std_dev = eta * std::sqrt(variance);
  auto prev = std::sqrt(abar_prev) * x0 +
              std::sqrt(std::max(1.0 - abar_prev - std_dev * std_dev, 0.0)) * eps;
  if (eta > 0.0) prev = prev + std_dev * noise;
  return prev;
}

std::vector<int> DdimTimesteps(int train_steps, int steps) {
  MTP_CHECK(steps >= 1 && steps <= train_steps, "DDIM steps ", steps);
  const int ratio = train_steps / steps;
  std::vector<int> ts;
  for (int i = steps - 1; i >= 0; --i) ts.push_back(i * ratio);
  return ts;
}

namespace {
at::Tensor TimeTensor(double value, int64_t batch, const at::TensorOptions& options) {
  return at::full({batch}, value, options.dtype(at::kFloat));
}
}  // namespace

at::Tensor SampleDdpm(const DdpmSchedule& schedule, const Denoiser& denoiser, at::IntArrayRef shape,
                      const at::TensorOptions& options, Generators& gen, bool clip_sample) {
  at::NoGradGuard no_grad;
  auto x = NoiseLike(at::empty(shape, options), gen);
  for (int t = schedule.steps - 1; t >= 0; --t) {
    auto eps = denoiser(x, TimeTensor(t, x.size(0), options));
    // Draw the step noise even at t = 0 would waste a draw; DDPM uses none there.
    auto noise = t > 0 ? NoiseLike(x, gen) : at::Tensor();
    x = DdpmStep(schedule, eps, t, x, noise, clip_sample);
  }
  return x;
}

at::Tensor SampleDdim(const DdpmSchedule& schedule, const Denoiser& denoiser, at::IntArrayRef shape,
                      const at::TensorOptions& options, int steps, double eta, Generators& gen,
                      bool clip_sample) {
  at::NoGradGuard no_grad;
  auto x = NoiseLike(at::empty(shape, options), gen);
  const auto ts = DdimTimesteps(schedule.steps, steps);
  const int ratio = schedule.steps / steps;
  for (int t : ts) {
    auto eps = denoiser(x, TimeTensor(t, x.size(0), options));
    auto noise = eta > 0.0 ? NoiseLike(x, gen) : at::Tensor();
    x = DdimStep(schedule, eps, t, t - ratio, x, eta, noise, clip_sample);
  }
  return x;
}

FlowMatchingPair MakeFlowMatchingPair(const at::Tensor& actions, double time_scale,
                                      at::Generator& gen) {
  const int64_t b = actions.size(0);
  auto t = at::rand({b}, gen, at::TensorOptions().dtype(at::kFloat)).to(actions.device());
  auto e = NoiseLike(actions, gen);
  std::vector<int64_t> shape(actions.dim(), 1);
  shape[0] = b;
  auto tb = t.reshape(shape);
  return {tb * actions + (1.0 - tb) * e, t * time_scale, actions - e};
}

at::Tensor SampleFlowEuler(const Denoiser& velocity, at::IntArrayRef shape,
                           const at::TensorOptions& options, int n_steps, double time_scale,
                           Generators& gen) {
  MTP_CHECK(n_steps >= 1, "Euler needs >= 1 step");
  at::NoGradGuard no_grad;
  auto x = NoiseLike(at::empty(shape, options), gen);
  const double dt = 1.0 / n_steps;
  for (int i = 0; i < n_steps; ++i) {
    auto v = velocity(x, TimeTensor(i * dt * time_scale, x.size(0), options));
    x = x + dt * v;
  }
  return x;
}

}  // namespace mtp::policy
