// Samplers for the action head: the DDPM squared-cosine schedule with
// its DDPM and DDIM reverse steps (epsilon prediction, x0 clipped to [-1, 1]), and conditional
// flow matching with Euler integration. Every random draw comes from the caller's generator
// (a CPU torch::Generator; noise is drawn on the CPU and moved to the sample's device, so a run
// draws the same numbers on every device).
#pragma once

#include <ATen/core/Generator.h>
#include <ATen/core/Tensor.h>

#include <functional>
#include <vector>

namespace mtp::policy {

// The network being sampled: x [B, T, A] and a time tensor [B] (DDPM step index, or flow time
// already multiplied by the time scale) -> epsilon or velocity [B, T, A].
using Denoiser = std::function<at::Tensor(const at::Tensor& x, const at::Tensor& time)>;

// The random streams of a batch. Either one generator for the whole batch (training), or one per
// batch row (evaluation: episode b draws all of its noise from gens[b], so its result does not
// depend on which other episodes share the batch).
using Generators = std::vector<at::Generator>;

// A CPU generator seeded by the caller.
at::Generator MakeGenerator(uint64_t seed);
// Standard normal noise of `like`'s shape, drawn on the CPU from `gen`, on `like`'s device.
at::Tensor NoiseLike(const at::Tensor& like, at::Generator& gen);
// The same from a batch's streams: one generator draws the whole tensor; B generators (B =
// like.size(0)) draw row b from gens[b]. One generator and a batch of one give the same numbers.
at::Tensor NoiseLike(const at::Tensor& like, Generators& gens);

// The DDPM noise schedule (diffusers' "squaredcos_cap_v2"): alpha_bar(s) = cos^2((s + 0.008) /
// 1.008 * pi / 2), beta_i = min(1 - alpha_bar((i + 1) / N) / alpha_bar(i / N), max_beta).
struct DdpmSchedule {
  int steps = 0;
  std::vector<double> betas, alphas, alphas_cumprod;
  static DdpmSchedule SquaredCosine(int steps, double max_beta = 0.999);
};

// Forward process q(x_t | x_0): sqrt(abar_t) x0 + sqrt(1 - abar_t) noise; t [B] int64 steps.
at::Tensor AddNoise(const DdpmSchedule& schedule, const at::Tensor& x0, const at::Tensor& noise,
                    const at::Tensor& t);

// One DDPM reverse step x_t -> x_{t-1} (diffusers DDPMScheduler, fixed_small variance) from the
// predicted noise `eps`; `noise` is used for t > 0.
at::Tensor DdpmStep(const DdpmSchedule& schedule, const at::Tensor& eps, int t, const at::Tensor& x,
                    const at::Tensor& noise, bool clip_sample);

// One DDIM step x_t -> x_{prev_t} (diffusers DDIMScheduler, set_alpha_to_one; prev_t < 0 means
// the final step to abar = 1); `noise` is used only when eta > 0.
at::Tensor DdimStep(const DdpmSchedule& schedule, const at::Tensor& eps, int t, int prev_t,
                    const at::Tensor& x, double eta, const at::Tensor& noise, bool clip_sample);

// DDIM's descending timesteps: {0, k, 2k, ...} reversed with k = train_steps / steps.
std::vector<int> DdimTimesteps(int train_steps, int steps);

// Full DDPM sampling from N(0, I) of `shape` over all schedule.steps steps.
at::Tensor SampleDdpm(const DdpmSchedule& schedule, const Denoiser& denoiser, at::IntArrayRef shape,
                      const at::TensorOptions& options, Generators& gens, bool clip_sample = true);

// DDIM sampling with `steps` steps.
at::Tensor SampleDdim(const DdpmSchedule& schedule, const Denoiser& denoiser, at::IntArrayRef shape,
                      const at::TensorOptions& options, int steps, double eta, Generators& gens,
                      bool clip_sample = true);

// Conditional flow matching training pair for z_t = t a + (1 - t) e: the interpolant, the time
// fed to the network (t * time_scale) and the target velocity a - e.
struct FlowMatchingPair {
  at::Tensor z_t, time, target;
};
// t ~ U[0, 1] and e ~ N(0, I) per sample, both from `gen`.
FlowMatchingPair MakeFlowMatchingPair(const at::Tensor& actions, double time_scale,
                                      at::Generator& gen);

// Euler integration of the velocity field from t = 0 (noise) to t = 1 in n_steps equal steps.
at::Tensor SampleFlowEuler(const Denoiser& velocity, at::IntArrayRef shape,
                           const at::TensorOptions& options, int n_steps, double time_scale,
                           Generators& gens);

}  // namespace mtp::policy
