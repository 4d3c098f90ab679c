// The action heads' sampler blocks, shared by the families whose head denoises a chunk: DDPM/DDIM
// (DP, MTP with mtp.head: diffusion) and conditional flow matching (FP, MTP). No torch here.
#pragma once

#include <string>

namespace mtp {
class ConfigFields;
}

namespace mtp::policy {

// DDPM/DDIM (DP).
struct DiffusionConfig {
  int train_steps = 100;
  std::string sampler = "ddpm";  // "ddpm" (100 steps) | "ddim"
  int ddim_steps = 10;
  double ddim_eta = 0.0;
  bool clip_sample = true;  // clip the predicted x0 to [-1, 1]
  // Network evaluations per sampled chunk: train_steps (DDPM) or ddim_steps (DDIM).
  int ChunkSteps() const { return sampler == "ddpm" ? train_steps : ddim_steps; }
  void Describe(ConfigFields* f);
};

// Conditional flow matching (FP, MTP).
struct FlowMatchingConfig {
  int n_steps = 10;          // Euler steps from t=0 (noise) to t=1
  double time_scale = 20.0;  // t is multiplied by this before the sinusoidal embedding
  void Describe(ConfigFields* f);
};

}  // namespace mtp::policy
