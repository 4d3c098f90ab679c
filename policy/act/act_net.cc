#include "policy/act/act_net.h"

#include <ATen/ATen.h>
#include <torch/nn/init.h>

#include <cmath>

#include "common/error.h"
#include "policy/op_profile.h"

namespace mtp::policy {
namespace nn = torch::nn;

at::Tensor SinePositionEmbedding2d(int64_t h, int64_t w, int64_t dim,
                                   const at::TensorOptions& options) {
  MTP_CHECK(dim % 4 == 0, "sine position embedding width ", dim, " is not a multiple of 4");
  const int64_t feats = dim / 2;
  const double scale = 2.0 * std::acos(-1.0), eps = 1e-6;
  auto opts = options.dtype(at::kFloat);
  // Cumulative sums of an all-ones mask, normalised by the last value (DETR, normalize=True).
  auto y = (at::arange(1, h + 1, opts) / (h + eps) * scale).view({h, 1}).expand({h, w});
  auto x = (at::arange(1, w + 1, opts) / (w + eps) * scale).view({1, w}).expand({h, w});
  auto k = at::arange(feats, opts);
  auto dim_t = at::pow(10000.0, 2.0 * at::floor(k / 2) / static_cast<double>(feats));
  auto encode = [&](const at::Tensor& e) {
    auto p = e.unsqueeze(-1) / dim_t;  // [h, w, feats]
    auto sin = p.slice(-1, 0, feats, 2).sin(), cos = p.slice(-1, 1, feats, 2).cos();
    return at::stack({sin, cos}, -1).flatten(-2);  // sin0, cos1, sin2, cos3, ...
  };
  return at::cat({encode(y), encode(x)}, -1).reshape({h * w, dim});
}

at::Tensor SinusoidTable(int64_t length, int64_t dim, const at::TensorOptions& options) {
  auto opts = options.dtype(at::kFloat);
  auto pos = at::arange(length, opts).unsqueeze(1);
  auto j = at::arange(dim, opts);
  auto angle = pos / at::pow(10000.0, 2.0 * at::floor(j / 2) / static_cast<double>(dim));
  auto even = (at::arange(dim, opts.dtype(at::kLong)) % 2 == 0);
  return at::where(even, angle.sin(), angle.cos());
}

at::Tensor KlDivergence(const at::Tensor& mu, const at::Tensor& logvar) {
  return (-0.5 * (1.0 + logvar - mu.pow(2) - logvar.exp())).sum(1).mean(0);
}

// ---------------------------------------------------------------------------------------------
// Transformer layers.

ActEncoderLayerImpl::ActEncoderLayerImpl(int d_model, int heads, int ff_dim, double dropout)
    : dropout_(dropout) {
  attn_ = register_module("attn", ActAttention(d_model, heads, dropout));
  ff1_ = register_module("ff1", nn::Linear(d_model, ff_dim));
  ff2_ = register_module("ff2", nn::Linear(ff_dim, d_model));
  norm1_ = register_module("norm1", LayerNormF32(nn::LayerNormOptions({d_model})));
  norm2_ = register_module("norm2", LayerNormF32(nn::LayerNormOptions({d_model})));
}

at::Tensor ActEncoderLayerImpl::forward(const at::Tensor& x, const at::Tensor& pos,
                                        at::Generator* gen) {
  auto qk = x + pos;
  auto y = norm1_->forward(x + GeneratorDropout(attn_->forward(qk, qk, x, gen), dropout_, gen));
  auto ff = ff2_->forward(GeneratorDropout(at::relu(ff1_->forward(y)), dropout_, gen));
  return norm2_->forward(y + GeneratorDropout(ff, dropout_, gen));
}

ActDecoderLayerImpl::ActDecoderLayerImpl(int d_model, int heads, int ff_dim, double dropout)
    : dropout_(dropout) {
  self_attn_ = register_module("self_attn", ActAttention(d_model, heads, dropout));
  cross_attn_ = register_module("cross_attn", ActAttention(d_model, heads, dropout));
  ff1_ = register_module("ff1", nn::Linear(d_model, ff_dim));
  ff2_ = register_module("ff2", nn::Linear(ff_dim, d_model));
  norm1_ = register_module("norm1", LayerNormF32(nn::LayerNormOptions({d_model})));
  norm2_ = register_module("norm2", LayerNormF32(nn::LayerNormOptions({d_model})));
  norm3_ = register_module("norm3", LayerNormF32(nn::LayerNormOptions({d_model})));
}

at::Tensor ActDecoderLayerImpl::forward(const at::Tensor& tgt, const at::Tensor& memory,
                                        const at::Tensor& pos, const at::Tensor& query_pos,
                                        at::Generator* gen) {
  auto qk = tgt + query_pos;
  auto x =
      norm1_->forward(tgt + GeneratorDropout(self_attn_->forward(qk, qk, tgt, gen), dropout_, gen));
  auto cross = cross_attn_->forward(x + query_pos, memory + pos, memory, gen);
  x = norm2_->forward(x + GeneratorDropout(cross, dropout_, gen));
  auto ff = ff2_->forward(GeneratorDropout(at::relu(ff1_->forward(x)), dropout_, gen));
  return norm3_->forward(x + GeneratorDropout(ff, dropout_, gen));
}

// ---------------------------------------------------------------------------------------------
// The network.

ActNetImpl::ActNetImpl(const PolicyConfig& config)
    : d_model_(config.act.d_model),
      latent_dim_(config.act.latent_dim),
      horizon_(config.obs.pred_horizon) {
  const ActConfig& a = config.act;
  const int d = a.d_model, s = config.state_dim, act = config.action_dim;
  backbone_ = register_module("backbone", ImageEncoder(config.encoder, /*feature_map_only=*/true));
  input_proj_ = register_module("input_proj",
                                nn::Conv2d(nn::Conv2dOptions(backbone_->trunk_channels(), d, 1)));
  state_proj_ = register_module("state_proj", nn::Linear(s, d));
  latent_out_proj_ = register_module("latent_out_proj", nn::Linear(a.latent_dim, d));
  // nn.Embedding's N(0, 1) initialisation, as ACT's query / position / CLS embeddings.
  additional_pos_ = register_parameter("additional_pos", at::randn({2, d}));
  query_embed_ = register_parameter("query_embed", at::randn({horizon_, d}));
  encoder_ = register_module("encoder", nn::ModuleList());
  for (int i = 0; i < a.enc_layers; ++i) {
    encoder_->push_back(ActEncoderLayer(d, a.heads, a.ff_dim, a.dropout));
  }
  decoder_ = register_module("decoder", nn::ModuleList());
  for (int i = 0; i < a.dec_layers; ++i) {
    decoder_->push_back(ActDecoderLayer(d, a.heads, a.ff_dim, a.dropout));
  }
  decoder_norm_ = register_module("decoder_norm", LayerNormF32(nn::LayerNormOptions({d})));
  {
    // DETR's Transformer._reset_parameters: Xavier-uniform for every matrix of the main
    // transformer (the CVAE encoder keeps the default initialisation, as in ACT).
    torch::NoGradGuard no_grad;
    for (auto* list : {&encoder_, &decoder_}) {
      for (auto& p : (*list)->parameters()) {
        if (p.dim() > 1) nn::init::xavier_uniform_(p);
      }
    }
  }
  action_head_ = register_module("action_head", nn::Linear(d, act));
  cls_embed_ = register_parameter("cls_embed", at::randn({1, d}));
  cvae_state_proj_ = register_module("cvae_state_proj", nn::Linear(s, d));
  cvae_action_proj_ = register_module("cvae_action_proj", nn::Linear(act, d));
  cvae_encoder_ = register_module("cvae_encoder", nn::ModuleList());
  for (int i = 0; i < a.cvae_layers; ++i) {
    cvae_encoder_->push_back(ActEncoderLayer(d, a.heads, a.ff_dim, a.dropout));
  }
  latent_proj_ = register_module("latent_proj", nn::Linear(d, 2 * a.latent_dim));
}

ActImageTokens ActNetImpl::EncodeImages(const at::Tensor& images) {
  MTP_STAGE("spatial_encoder");
  MTP_CHECK(images.dim() == 5, "ACT images must be [B, n, C, h, w], got ", images.sizes());
  const int64_t b = images.size(0), n = images.size(1);
  auto maps = input_proj_->forward(backbone_->FeatureMap(images.flatten(0, 1)));
  const int64_t h = maps.size(2), w = maps.size(3);
  ActImageTokens out;
  // [B*n, D, h, w] -> [B, n*h*w, D]: frame-major, then row-major cells.
  out.tokens =
      maps.reshape({b, n, d_model_, h * w}).permute({0, 1, 3, 2}).reshape({b, n * h * w, d_model_});
  out.pos = SinePositionEmbedding2d(h, w, d_model_, maps.options()).repeat({n, 1});
  return out;
}

at::Tensor ActNetImpl::Decode(const ActImageTokens& image, const at::Tensor& state,
                              const at::Tensor& latent, at::Generator* gen) {
  MTP_STAGE("transformer");
  const int64_t b = state.size(0);
  auto src = at::cat({latent_out_proj_->forward(latent).unsqueeze(1),
                      state_proj_->forward(state).unsqueeze(1), image.tokens},
                     1);
  auto pos = at::cat({additional_pos_, image.pos}, 0).unsqueeze(0);
  for (const auto& layer : *encoder_) src = layer->as<ActEncoderLayer>()->forward(src, pos, gen);
  auto query_pos = query_embed_.unsqueeze(0);
  auto tgt = at::zeros({b, horizon_, d_model_}, src.options());
  for (const auto& layer : *decoder_) {
    tgt = layer->as<ActDecoderLayer>()->forward(tgt, src, pos, query_pos, gen);
  }
  return action_head_->forward(decoder_norm_->forward(tgt));
}

std::pair<at::Tensor, at::Tensor> ActNetImpl::Posterior(const at::Tensor& state,
                                                        const at::Tensor& actions,
                                                        at::Generator* gen) {
  MTP_STAGE("cvae_encoder");
  const int64_t b = state.size(0);
  auto x =
      at::cat({cls_embed_.unsqueeze(0).expand({b, 1, d_model_}),
               cvae_state_proj_->forward(state).unsqueeze(1), cvae_action_proj_->forward(actions)},
              1);
  auto pos = SinusoidTable(x.size(1), d_model_, x.options()).unsqueeze(0);
  for (const auto& layer : *cvae_encoder_) {
    x = layer->as<ActEncoderLayer>()->forward(x, pos, gen);
  }
  auto stats = latent_proj_->forward(x.select(1, 0));
  return {stats.slice(1, 0, latent_dim_), stats.slice(1, latent_dim_, 2 * latent_dim_)};
}

}  // namespace mtp::policy
