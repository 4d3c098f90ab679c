// The MTP network: a spatial stream (image encoder on the current RGB frame),
// a temporal stream (one image encoder with 2 input channels shared by the T flows, + a learned
// temporal position embedding), a fusion of the T flow tokens into f_opt (TempoFormer and the
// ablations of MtpConfig::fusion), and Diffusion Policy's conditional U-Net conditioned on
// concat(f_spat, f_opt, agent state).
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/normalization.h>

#include "policy/config.h"
#include "policy/networks.h"
#include "policy/unet/unet_net.h"

namespace mtp::policy {

// Linear(in, hidden) -> GELU -> (dropout) -> Linear(hidden, out).
class MlpImpl : public torch::nn::Module {
 public:
  MlpImpl(int in, int hidden, int out, double dropout);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::Linear fc0_{nullptr}, fc1_{nullptr};
  double dropout_ = 0.0;
};
TORCH_MODULE(Mlp);

// One pre-norm transformer block: x + Attn(LN(x)), then x + MLP(LN(x)).
class TempoBlockImpl : public torch::nn::Module {
 public:
  TempoBlockImpl(int d_model, int heads, int hidden, double dropout);
  torch::Tensor forward(const torch::Tensor& x);

 private:
  LayerNormF32 norm0_{nullptr}, norm1_{nullptr};
  MultiHeadAttention attn_{nullptr};
  Mlp mlp_{nullptr};
};
TORCH_MODULE(TempoBlock);

class MtpNetImpl : public torch::nn::Module {
 public:
  explicit MtpNetImpl(const PolicyConfig& config);
  // Current frames [B, 3, h, w] float in [-1, 1] -> f_spat [B, feature_dim].
  torch::Tensor EncodeSpatial(const torch::Tensor& images);
  // Flows [N, 2, h, w] network input -> tokens [N, d_model] (no position embedding).
  torch::Tensor EncodeFlows(const torch::Tensor& flows);
  // f_spat [B, F], flow tokens [B, T, d_model] (oldest first), normalised state [B, S]
  // -> the U-Net condition [B, cond_dim()].
  torch::Tensor Condition(const torch::Tensor& spatial, const torch::Tensor& tokens,
                          const torch::Tensor& state);
  // The denoiser / velocity field on [B, H, A] given time [B] and the condition.
  torch::Tensor forward(const torch::Tensor& sample, const torch::Tensor& time,
                        const torch::Tensor& cond);
  int cond_dim() const { return cond_dim_; }
  ImageEncoder& spatial_encoder() { return spatial_; }
  ImageEncoder& flow_encoder() { return flow_encoder_; }
  ConditionalUnet1D& unet() { return unet_; }
  // Parameters the tests inspect (undefined when the fusion has none).
  const torch::Tensor& position_embedding() const { return position_; }
  const torch::Tensor& cls_query() const { return cls_; }
  const torch::Tensor& average_weights() const { return weights_; }

 private:
  std::string fusion_;
  int steps_ = 0, d_model_ = 0, cond_dim_ = 0;
  ImageEncoder spatial_{nullptr}, flow_encoder_{nullptr};
  torch::Tensor position_;  // [T, d_model]
  torch::Tensor cls_;       // [1, 1, d_model]
  torch::Tensor weights_;   // [T]
  torch::nn::ModuleList blocks_{nullptr};
  LayerNormF32 pool_norm_{nullptr}, out_norm_{nullptr};
  torch::nn::Linear query_proj_{nullptr};  // cross_attention: f_spat -> d_model
  MultiHeadAttention pool_{nullptr};
  Mlp out_mlp_{nullptr};
  ConditionalUnet1D unet_{nullptr};
};
TORCH_MODULE(MtpNet);

// Width of f_opt for a config (d_opt, d_model for average, T * d_model for two_stream).
int FlowFeatureDim(const PolicyConfig& config);
// The flow encoder's config: the encoder block with 2 input channels, width d_model and
// mtp.flow_channels where set.
EncoderConfig FlowEncoderConfig(const PolicyConfig& config);

}  // namespace mtp::policy
