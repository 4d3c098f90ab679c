// ACT, Action Chunking with Transformers (Zhao et al. 2023; docs/policy.md "ACT"): a conditional
// VAE whose decoder is a DETR-style transformer. The image encoder's trunk feature map (one token
// per cell, 2-D sinusoidal position embedding), a latent token and an agent-state token go
// through a transformer encoder; learned queries (one per chunk step) cross-attend to it in the
// decoder and a linear head maps them to actions. In training a second transformer encoder over
// [CLS, state, action chunk] gives the latent's posterior (mean, log-variance); at inference the
// latent is 0, so a chunk is a deterministic function of the observation.
#pragma once

#include <torch/nn/modules/container/modulelist.h>

#include <utility>
#include <vector>

#include "policy/config.h"
#include "policy/networks.h"

namespace mtp::policy {

// DETR's 2-D sine position embedding (normalised, scale 2 pi, temperature 10000) of an h x w
// grid -> [h * w, dim], row-major cells; channels [0, dim/2) encode the row, [dim/2, dim) the
// column, each as interleaved (sin, cos) pairs. dim must be divisible by 4.
at::Tensor SinePositionEmbedding2d(int64_t h, int64_t w, int64_t dim,
                                   const at::TensorOptions& options);
// The 1-D sinusoid table of "Attention is all you need" -> [length, dim] (the CVAE encoder's
// fixed position embedding).
at::Tensor SinusoidTable(int64_t length, int64_t dim, const at::TensorOptions& options);
// KL(N(mu, exp(logvar)) || N(0, I)) summed over the latent dimensions, averaged over the batch:
// mean_b sum_j -0.5 (1 + logvar - mu^2 - exp(logvar)). mu, logvar [B, L] -> scalar.
at::Tensor KlDivergence(const at::Tensor& mu, const at::Tensor& logvar);

// ACT's attention: PyTorch MultiheadAttention's initialisation and query scaling, dropout from
// the training run's generator.
inline MultiHeadAttention ActAttention(int d_model, int heads, double dropout) {
  return MultiHeadAttention(AttentionOptions{d_model, heads, dropout, true, true, true});
}

// DETR's post-norm encoder layer: the position embedding is added to queries and keys only.
class ActEncoderLayerImpl : public torch::nn::Module {
 public:
  ActEncoderLayerImpl(int d_model, int heads, int ff_dim, double dropout);
  // x [B, L, D], pos [1 or B, L, D] -> [B, L, D].
  at::Tensor forward(const at::Tensor& x, const at::Tensor& pos, at::Generator* gen);

 private:
  MultiHeadAttention attn_{nullptr};
  torch::nn::Linear ff1_{nullptr}, ff2_{nullptr};
  LayerNormF32 norm1_{nullptr}, norm2_{nullptr};
  double dropout_ = 0.0;
};
TORCH_MODULE(ActEncoderLayer);

// DETR's post-norm decoder layer: self-attention of the queries, cross-attention to the
// encoder's memory, feed-forward.
class ActDecoderLayerImpl : public torch::nn::Module {
 public:
  ActDecoderLayerImpl(int d_model, int heads, int ff_dim, double dropout);
  // tgt [B, Q, D], memory [B, L, D], pos [1, L, D], query_pos [1, Q, D] -> [B, Q, D].
  at::Tensor forward(const at::Tensor& tgt, const at::Tensor& memory, const at::Tensor& pos,
                     const at::Tensor& query_pos, at::Generator* gen);

 private:
  MultiHeadAttention self_attn_{nullptr}, cross_attn_{nullptr};
  torch::nn::Linear ff1_{nullptr}, ff2_{nullptr};
  LayerNormF32 norm1_{nullptr}, norm2_{nullptr}, norm3_{nullptr};
  double dropout_ = 0.0;
};
TORCH_MODULE(ActDecoderLayer);

// The image tokens of a batch of observation windows.
struct ActImageTokens {
  at::Tensor tokens;  // [B, N, D]: every cell of every frame's projected feature map
  at::Tensor pos;     // [N, D]: their 2-D sine embedding (each frame the same, as ACT's cameras)
};

// ACT's network: backbone + the transformer (the CVAE decoder) + the CVAE encoder.
class ActNetImpl : public torch::nn::Module {
 public:
  explicit ActNetImpl(const PolicyConfig& config);
  // images [B, n_obs, 3, h, w] float in [-1, 1] -> tokens.
  ActImageTokens EncodeImages(const at::Tensor& images);
  // The chunk [B, pred_horizon, A] (normalised) from image tokens, the normalised current state
  // [B, S] and a latent [B, latent_dim]. `gen` drives dropout (null: none).
  at::Tensor Decode(const ActImageTokens& image, const at::Tensor& state, const at::Tensor& latent,
                    at::Generator* gen);
  // The posterior (mean, log-variance) [B, latent_dim] each, from the normalised state [B, S]
  // and action chunk [B, pred_horizon, A].
  std::pair<at::Tensor, at::Tensor> Posterior(const at::Tensor& state, const at::Tensor& actions,
                                              at::Generator* gen);
  ImageEncoder& backbone() { return backbone_; }
  torch::nn::Linear& latent_proj() { return latent_proj_; }

 private:
  int d_model_ = 0, latent_dim_ = 0, horizon_ = 0;
  ImageEncoder backbone_{nullptr};
  torch::nn::Conv2d input_proj_{nullptr};
  torch::nn::Linear state_proj_{nullptr}, latent_out_proj_{nullptr}, action_head_{nullptr};
  at::Tensor additional_pos_;  // [2, D] learned positions of the latent and state tokens
  at::Tensor query_embed_;     // [pred_horizon, D] learned decoder queries
  torch::nn::ModuleList encoder_{nullptr}, decoder_{nullptr};
  LayerNormF32 decoder_norm_{nullptr};
  // CVAE encoder.
  at::Tensor cls_embed_;  // [1, D]
  torch::nn::Linear cvae_state_proj_{nullptr}, cvae_action_proj_{nullptr}, latent_proj_{nullptr};
  torch::nn::ModuleList cvae_encoder_{nullptr};
};
TORCH_MODULE(ActNet);

}  // namespace mtp::policy
