#include "policy/unet/unet_net.h"

#include <torch/nn/functional/activation.h>

#include <cmath>

#include "common/error.h"
#include "policy/op_profile.h"

namespace mtp::policy {
namespace nn = torch::nn;

// ---------------------------------------------------------------------------------------------
// Conditional U-Net.

namespace {
// In fp32 whatever the input (libtorch 1.13 has no bf16 CPU Mish; see GroupNormF32).
torch::Tensor Mish(const torch::Tensor& x) {
  return torch::mish(x.scalar_type() == at::kFloat ? x : x.to(at::kFloat));
}
}  // namespace

Conv1dBlockImpl::Conv1dBlockImpl(int in_channels, int out_channels, int kernel_size, int n_groups) {
  conv_ = register_module(
      "conv",
      nn::Conv1d(
          nn::Conv1dOptions(in_channels, out_channels, kernel_size).padding(kernel_size / 2)));
  norm_ = register_module("norm", GroupNormF32(nn::GroupNormOptions(n_groups, out_channels)));
}

torch::Tensor Conv1dBlockImpl::forward(const torch::Tensor& x) {
  return Mish(norm_->forward(conv_->forward(x)));
}

CondResBlockImpl::CondResBlockImpl(int in_channels, int out_channels, int cond_dim, int kernel_size,
                                   int n_groups)
    : out_channels_(out_channels) {
  block0_ =
      register_module("block0", Conv1dBlock(in_channels, out_channels, kernel_size, n_groups));
  block1_ =
      register_module("block1", Conv1dBlock(out_channels, out_channels, kernel_size, n_groups));
  // FiLM: per-channel scale and bias (cond_predict_scale=True in Diffusion Policy).
  film_ = register_module("film", nn::Linear(cond_dim, 2 * out_channels));
  if (in_channels != out_channels) {
    residual_ =
        register_module("residual", nn::Conv1d(nn::Conv1dOptions(in_channels, out_channels, 1)));
  }
}

torch::Tensor CondResBlockImpl::forward(const torch::Tensor& x, const torch::Tensor& cond) {
  return ForwardFilm(x, film_->forward(Mish(cond)));
}

torch::Tensor CondResBlockImpl::ForwardFilm(const torch::Tensor& x, const torch::Tensor& film_out) {
  auto out = block0_->forward(x);
  auto film = film_out.unsqueeze(-1);  // [B, 2 * out, 1]
  auto scale = film.narrow(1, 0, out_channels_);
  auto bias = film.narrow(1, out_channels_, out_channels_);
  out = block1_->forward(scale * out + bias);
  return out + (residual_ ? residual_->forward(x) : x);
}

ConditionalUnet1DImpl::ConditionalUnet1DImpl(int action_dim, int global_cond_dim,
                                             const UnetConfig& config)
    : time_embed_dim_(config.time_embed_dim) {
  const int dsed = config.time_embed_dim;
  time_fc0_ = register_module("time_fc0", nn::Linear(dsed, 4 * dsed));
  time_fc1_ = register_module("time_fc1", nn::Linear(4 * dsed, dsed));
  const int cond_dim = dsed + global_cond_dim;
  const int k = config.kernel_size, g = config.n_groups;
  std::vector<int> dims = {action_dim};
  dims.insert(dims.end(), config.down_dims.begin(), config.down_dims.end());
  const int levels = static_cast<int>(config.down_dims.size());
  for (int i = 0; i < levels; ++i) {
    const int in = dims[i], out = dims[i + 1];
    const std::string name = "down" + std::to_string(i);
    Level level;
    level.res0 = register_module(name + "_res0", CondResBlock(in, out, cond_dim, k, g));
    level.res1 = register_module(name + "_res1", CondResBlock(out, out, cond_dim, k, g));
    if (i + 1 < levels) {
      level.down = register_module(name + "_down",
                                   nn::Conv1d(nn::Conv1dOptions(out, out, 3).stride(2).padding(1)));
    }
    down_.push_back(level);
  }
  const int mid = config.down_dims.back();
  mid0_ = register_module("mid0", CondResBlock(mid, mid, cond_dim, k, g));
  mid1_ = register_module("mid1", CondResBlock(mid, mid, cond_dim, k, g));
  // Up path over reversed(in_out[1:]) as in Diffusion Policy: every up level upsamples, and the
  // first level's skip tensor is never used (its output is at full resolution already).
  for (int i = levels - 1, j = 0; i >= 1; --i, ++j) {
    const int in = dims[i], out = dims[i + 1];  // in_out[i] = (dims[i], dims[i+1])
    const std::string name = "up" + std::to_string(j);
    Level level;
    level.res0 = register_module(name + "_res0", CondResBlock(2 * out, in, cond_dim, k, g));
    level.res1 = register_module(name + "_res1", CondResBlock(in, in, cond_dim, k, g));
    level.up = register_module(
        name + "_up",
        nn::ConvTranspose1d(nn::ConvTranspose1dOptions(in, in, 4).stride(2).padding(1)));
    up_.push_back(level);
  }
  for (auto& level : down_) film_blocks_.insert(film_blocks_.end(), {level.res0, level.res1});
  film_blocks_.insert(film_blocks_.end(), {mid0_, mid1_});
  for (auto& level : up_) film_blocks_.insert(film_blocks_.end(), {level.res0, level.res1});
  const int start = config.down_dims.front();
  final_block_ = register_module("final_block", Conv1dBlock(start, start, k, g));
  final_conv_ = register_module("final_conv", nn::Conv1d(nn::Conv1dOptions(start, action_dim, 1)));
}

torch::Tensor ConditionalUnet1DImpl::TimeEmbedding(const torch::Tensor& time,
                                                   const torch::Tensor& sample) {
  auto t = time;
  if (t.dim() == 0) t = t.expand({sample.size(0)});
  auto temb = SinusoidalEmbedding(t.to(sample.device()), time_embed_dim_);
  return time_fc1_->forward(Mish(time_fc0_->forward(temb)));
}

template <class Block>
torch::Tensor ConditionalUnet1DImpl::Body(const torch::Tensor& sample, Block&& block) {
  auto x = sample.transpose(1, 2);  // [B, A, T]
  std::vector<torch::Tensor> skips;
  size_t i = 0;
  for (auto& level : down_) {
    x = block(i++, x);
    x = block(i++, x);
    skips.push_back(x);
    if (level.down) x = level.down->forward(x);
  }
  x = block(i++, x);
  x = block(i++, x);
  for (auto& level : up_) {
    x = torch::cat({x, skips.back()}, 1);
    skips.pop_back();
    x = block(i++, x);
    x = block(i++, x);
    x = level.up->forward(x);
  }
  x = final_conv_->forward(final_block_->forward(x));
  return x.transpose(1, 2);
}

torch::Tensor ConditionalUnet1DImpl::forward(const torch::Tensor& sample, const torch::Tensor& time,
                                             const torch::Tensor& global_cond) {
  MTP_STAGE("unet");
  auto cond = torch::cat({TimeEmbedding(time, sample), global_cond}, 1);
  return Body(sample,
              [&](size_t i, const torch::Tensor& x) { return film_blocks_[i]->forward(x, cond); });
}

UnetCondition ConditionalUnet1DImpl::PrepareCondition(const torch::Tensor& global_cond) {
  const auto g = Mish(global_cond);
  const int64_t cond_width = time_embed_dim_ + global_cond.size(1);
  std::vector<torch::Tensor> global_parts, time_weights;
  for (auto& block : film_blocks_) {
    const auto& w = block->film()->weight;  // [2 * out, time_embed_dim + G]
    MTP_CHECK(w.size(1) == cond_width, "global condition of width ", global_cond.size(1),
              " for a U-Net built for ", w.size(1) - time_embed_dim_);
    global_parts.push_back(torch::addmm(
        block->film()->bias, g, w.narrow(1, time_embed_dim_, w.size(1) - time_embed_dim_).t()));
    time_weights.push_back(w.narrow(1, 0, time_embed_dim_));
  }
  return {torch::cat(global_parts, 1), torch::cat(time_weights, 0).t().contiguous()};
}

torch::Tensor ConditionalUnet1DImpl::ForwardPrepared(const torch::Tensor& sample,
                                                     const torch::Tensor& time,
                                                     const UnetCondition& cond) {
  // All FiLM layers' time halves in one GEMM: [B, F].
  auto film = torch::addmm(cond.film_global, Mish(TimeEmbedding(time, sample)), cond.time_weight);
  int64_t offset = 0;
  return Body(sample, [&](size_t i, const torch::Tensor& x) {
    const int64_t width = 2 * film_blocks_[i]->out_channels();
    auto out = film_blocks_[i]->ForwardFilm(x, film.narrow(1, offset, width));
    offset += width;
    return out;
  });
}

// ---------------------------------------------------------------------------------------------

ObsUnetNetImpl::ObsUnetNetImpl(const PolicyConfig& config) {
  encoder_ = register_module("encoder", ImageEncoder(config.encoder));
  const int global_cond = config.obs.n_obs_steps * (config.encoder.feature_dim + config.state_dim);
  unet_ = register_module("unet", ConditionalUnet1D(config.action_dim, global_cond, config.unet));
}

torch::Tensor ObsUnetNetImpl::EncodeObs(const torch::Tensor& images, const torch::Tensor& state) {
  MTP_STAGE("spatial_encoder");
  const int64_t b = images.size(0), n = images.size(1);
  auto feats = encoder_->forward(images.flatten(0, 1)).reshape({b, n, -1});
  return torch::cat({feats, state}, -1).reshape({b, -1});
}

torch::Tensor ObsUnetNetImpl::forward(const torch::Tensor& sample, const torch::Tensor& time,
                                      const torch::Tensor& obs_feature) {
  return unet_->forward(sample, time, obs_feature);
}

}  // namespace mtp::policy
