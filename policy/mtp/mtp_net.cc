#include "policy/mtp/mtp_net.h"

#include <ATen/ATen.h>
#include <torch/nn/functional/activation.h>
#include <torch/nn/init.h>

#include <cmath>

#include "common/error.h"
#include "policy/op_profile.h"

namespace mtp::policy {
namespace nn = torch::nn;

MlpImpl::MlpImpl(int in, int hidden, int out, double dropout) : dropout_(dropout) {
  fc0_ = register_module("fc0", nn::Linear(in, hidden));
  fc1_ = register_module("fc1", nn::Linear(hidden, out));
}

torch::Tensor MlpImpl::forward(const torch::Tensor& x) {
  auto h = at::gelu(fc0_(x));
  if (dropout_ > 0.0 && is_training()) h = at::dropout(h, dropout_, true);
  return fc1_(h);
}

TempoBlockImpl::TempoBlockImpl(int d_model, int heads, int hidden, double dropout) {
  norm0_ = register_module("norm0", LayerNormF32(nn::LayerNormOptions({d_model})));
  attn_ = register_module("attn", MultiHeadAttention(AttentionOptions{d_model, heads, dropout}));
  norm1_ = register_module("norm1", LayerNormF32(nn::LayerNormOptions({d_model})));
  mlp_ = register_module("mlp", Mlp(d_model, hidden, d_model, dropout));
}

torch::Tensor TempoBlockImpl::forward(const torch::Tensor& x) {
  auto h = norm0_(x);
  auto y = x + attn_(h, h, h);
  return y + mlp_(norm1_(y));
}

EncoderConfig FlowEncoderConfig(const PolicyConfig& c) {
  EncoderConfig e = c.encoder;
  e.in_channels = 2;
  e.feature_dim = c.mtp.d_model;
  if (!c.mtp.flow_channels.empty()) e.channels = c.mtp.flow_channels;
  return e;
}

int FlowFeatureDim(const PolicyConfig& c) {
  if (c.mtp.fusion == "average") return c.mtp.d_model;
  if (c.mtp.fusion == "two_stream") return c.optical_flow.steps * c.mtp.d_model;
  return c.mtp.d_opt;
}

MtpNetImpl::MtpNetImpl(const PolicyConfig& c)
    : fusion_(c.mtp.fusion), steps_(c.optical_flow.steps), d_model_(c.mtp.d_model) {
  const auto& m = c.mtp;
  EncoderConfig spatial = c.encoder;
  spatial.in_channels = 3;
  spatial_ = register_module("spatial_encoder", ImageEncoder(spatial));
  flow_encoder_ = register_module("flow_encoder", ImageEncoder(FlowEncoderConfig(c)));
  const int d = m.d_model, hidden = std::max(1, static_cast<int>(std::lround(m.mlp_ratio * d)));
  if (fusion_ != "two_stream" && fusion_ != "average") {
    // ViT-style initialisation of the learned embeddings (std 0.02).
    position_ = register_parameter("position_embedding", at::randn({steps_, d}) * 0.02);
    out_norm_ = register_module("out_norm", LayerNormF32(nn::LayerNormOptions({d})));
  }
  if (fusion_ == "tempoformer") {
    blocks_ = register_module("blocks", nn::ModuleList());
    for (int i = 0; i < m.layers; ++i)
      blocks_->push_back(TempoBlock(d, m.heads, hidden, m.dropout));
    cls_ = register_parameter("cls_query", at::randn({1, 1, d}) * 0.02);
    pool_norm_ = register_module("pool_norm", LayerNormF32(nn::LayerNormOptions({d})));
    pool_ = register_module("pool", MultiHeadAttention(AttentionOptions{d, m.heads, m.dropout}));
    out_mlp_ = register_module("out_mlp", Mlp(d, hidden, m.d_opt, m.dropout));
  } else if (fusion_ == "cross_attention") {
    query_proj_ = register_module("query_proj", nn::Linear(c.encoder.feature_dim, d));
    pool_norm_ = register_module("pool_norm", LayerNormF32(nn::LayerNormOptions({d})));
    pool_ = register_module("pool", MultiHeadAttention(AttentionOptions{d, m.heads, m.dropout}));
    out_mlp_ = register_module("out_mlp", Mlp(d, hidden, m.d_opt, m.dropout));
  } else if (fusion_ == "concat") {
    out_mlp_ = register_module("out_mlp", Mlp(steps_ * d, hidden, m.d_opt, m.dropout));
  } else if (fusion_ == "average") {
    weights_ = register_parameter("average_weights", at::full({steps_}, 1.0 / steps_));
  } else {
    MTP_CHECK(fusion_ == "two_stream", "unvalidated mtp.fusion ", fusion_);
  }
  cond_dim_ = c.encoder.feature_dim + FlowFeatureDim(c) + c.state_dim;
  unet_ = register_module("unet", ConditionalUnet1D(c.action_dim, cond_dim_, c.unet));
}

torch::Tensor MtpNetImpl::EncodeSpatial(const torch::Tensor& images) {
  MTP_STAGE("spatial_encoder");
  return spatial_(images);
}

torch::Tensor MtpNetImpl::EncodeFlows(const torch::Tensor& flows) {
  MTP_STAGE("flow_encoder");
  return flow_encoder_(flows);
}

torch::Tensor MtpNetImpl::Condition(const torch::Tensor& spatial, const torch::Tensor& tokens,
                                    const torch::Tensor& state) {
  MTP_STAGE("fusion");
  const int64_t b = tokens.size(0);
  MTP_CHECK(tokens.dim() == 3 && tokens.size(1) == steps_ && tokens.size(2) == d_model_,
            "flow tokens of shape ", tokens.sizes());
  torch::Tensor f_opt;
  if (fusion_ == "two_stream") {
    f_opt = tokens.reshape({b, -1});
  } else if (fusion_ == "average") {
    f_opt = (tokens * weights_.view({1, steps_, 1})).sum(1);
  } else {
    auto x = tokens + position_.unsqueeze(0);
    if (fusion_ == "tempoformer") {
      for (const auto& block : *blocks_) x = block->as<TempoBlock>()->forward(x);
      auto kv = pool_norm_(x);
      auto pooled = pool_(cls_.expand({b, 1, d_model_}), kv, kv).squeeze(1) + cls_.view({1, -1});
      f_opt = out_mlp_(out_norm_(pooled));
    } else if (fusion_ == "cross_attention") {
      auto q = query_proj_(spatial).unsqueeze(1);
      auto kv = pool_norm_(x);
      auto pooled = (pool_(q, kv, kv) + q).squeeze(1);
      f_opt = out_mlp_(out_norm_(pooled));
    } else {  // concat
      f_opt = out_mlp_(out_norm_(x).reshape({b, -1}));
    }
  }
  return at::cat({spatial, f_opt, state}, 1);
}

torch::Tensor MtpNetImpl::forward(const torch::Tensor& sample, const torch::Tensor& time,
                                  const torch::Tensor& cond) {
  return unet_(sample, time, cond);
}

}  // namespace mtp::policy
