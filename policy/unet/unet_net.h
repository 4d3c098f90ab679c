// Diffusion Policy's ConditionalUnet1D with FiLM conditioning (DP's and FP's denoiser, MTP's
// action head) and the DP/FP network around it. Device-agnostic like every module here.
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/modules/linear.h>

#include <vector>

#include "policy/config.h"
#include "policy/networks.h"

namespace mtp::policy {

// Conv1d(k, padding k/2) -> GroupNorm(n_groups) -> Mish.
class Conv1dBlockImpl : public torch::nn::Module {
 public:
  Conv1dBlockImpl(int in_channels, int out_channels, int kernel_size, int n_groups);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::Conv1d conv_{nullptr};
  GroupNormF32 norm_{nullptr};
};
TORCH_MODULE(Conv1dBlock);

// ConditionalResidualBlock1D: block0 -> FiLM (scale, bias from Mish -> Linear(cond)) -> block1,
// plus a 1x1-conv residual when the channel count changes.
class CondResBlockImpl : public torch::nn::Module {
 public:
  CondResBlockImpl(int in_channels, int out_channels, int cond_dim, int kernel_size, int n_groups);
  // x [B, in, T], cond [B, cond_dim] -> [B, out, T].
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& cond);
  // The same with the FiLM output film_(Mish(cond)) [B, 2 * out] computed by the caller.
  torch::Tensor ForwardFilm(const torch::Tensor& x, const torch::Tensor& film);
  torch::nn::Linear& film() { return film_; }
  int out_channels() const { return out_channels_; }

 private:
  Conv1dBlock block0_{nullptr}, block1_{nullptr};
  torch::nn::Linear film_{nullptr};
  torch::nn::Conv1d residual_{nullptr};  // null when in == out (identity)
  int out_channels_ = 0;
};
TORCH_MODULE(CondResBlock);

// The global-condition half of every FiLM projection of a ConditionalUnet1D, for one chunk.
// Each FiLM layer is Linear(Mish([temb; g])) and Mish acts per element, so
// W Mish([temb; g]) + b = W_t Mish(temb) + (W_g Mish(g) + b): the bracket is constant over the
// sampler's steps (the observation does not change within a chunk) and is computed once here;
// each step then needs one GEMM of Mish(temb) with the time columns of all FiLM layers.
struct UnetCondition {
  torch::Tensor film_global;  // [B, F]: W_g Mish(g) + b of every FiLM layer, concatenated
  torch::Tensor time_weight;  // [time_embed_dim, F]: the W_t of every FiLM layer, transposed
};

// Diffusion Policy's ConditionalUnet1D. The condition is [time embedding, global_cond], the
// time embedding sinusoidal(time_embed_dim) -> Linear(x4) -> Mish -> Linear.
class ConditionalUnet1DImpl : public torch::nn::Module {
 public:
  ConditionalUnet1DImpl(int action_dim, int global_cond_dim, const UnetConfig& config);
  // sample [B, T, action_dim], time [B] (step index or scaled flow time), global_cond [B, G]
  // -> [B, T, action_dim].
  torch::Tensor forward(const torch::Tensor& sample, const torch::Tensor& time,
                        const torch::Tensor& global_cond);
  // The per-chunk half of the FiLM projections (same parameters: checkpoints do not change).
  UnetCondition PrepareCondition(const torch::Tensor& global_cond);
  // forward() with the condition prepared by PrepareCondition(global_cond); equal to
  // forward(sample, time, global_cond) up to float rounding.
  // (Not an overload of forward: ModuleHolder::operator() needs forward unambiguous.)
  torch::Tensor ForwardPrepared(const torch::Tensor& sample, const torch::Tensor& time,
                                const UnetCondition& cond);

 private:
  // The U-Net body on sample [B, T, A]; `block(i, x)` runs the i-th CondResBlock of
  // film_blocks_ (the two forwards differ only in where its FiLM output comes from).
  template <class Block>
  torch::Tensor Body(const torch::Tensor& sample, Block&& block);
  // sinusoidal -> Linear -> Mish -> Linear of time [B] (or a scalar) -> [B, time_embed_dim].
  torch::Tensor TimeEmbedding(const torch::Tensor& time, const torch::Tensor& sample);

  struct Level {
    CondResBlock res0{nullptr}, res1{nullptr};
    torch::nn::Conv1d down{nullptr};         // null on the last down level
    torch::nn::ConvTranspose1d up{nullptr};  // up levels only
  };
  int time_embed_dim_ = 0;
  torch::nn::Linear time_fc0_{nullptr}, time_fc1_{nullptr};
  std::vector<Level> down_, up_;
  CondResBlock mid0_{nullptr}, mid1_{nullptr};
  std::vector<CondResBlock> film_blocks_;  // every CondResBlock in the order forward runs them
  Conv1dBlock final_block_{nullptr};
  torch::nn::Conv1d final_conv_{nullptr};
};
TORCH_MODULE(ConditionalUnet1D);

// The DP/FP network: one shared image encoder per observation step, the observation feature
// concat_i [image feature_i, state_i], and the U-Net conditioned on it.
class ObsUnetNetImpl : public torch::nn::Module {
 public:
  ObsUnetNetImpl(const PolicyConfig& config);
  // images [B, n_obs, C, h, w] float in [-1, 1], state [B, n_obs, S] normalised
  // -> [B, n_obs * (feature_dim + S)].
  torch::Tensor EncodeObs(const torch::Tensor& images, const torch::Tensor& state);
  // The denoiser / velocity field on [B, T, A] given time [B] and the observation feature.
  torch::Tensor forward(const torch::Tensor& sample, const torch::Tensor& time,
                        const torch::Tensor& obs_feature);
  ImageEncoder& encoder() { return encoder_; }
  ConditionalUnet1D& unet() { return unet_; }

 private:
  ImageEncoder encoder_{nullptr};
  ConditionalUnet1D unet_{nullptr};
};
TORCH_MODULE(ObsUnetNet);

}  // namespace mtp::policy
