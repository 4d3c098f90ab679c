#include "policy/act/act_policy.h"

#include <ATen/ATen.h>
#include <torch/nn/init.h>

#include <cmath>

#include "common/config.h"
#include "common/error.h"
#include "policy/inference_guard.h"
#include "policy/op_profile.h"

namespace mtp::policy {
namespace nn = torch::nn;

void ValidateActConfig(const PolicyConfig& c) {
  const ActConfig& a = c.act;
  Require(a.heads >= 1, "act.heads", ">= 1", a.heads);
  // The 2-D sine embedding splits d_model into (row, column) halves of (sin, cos) pairs.
  Require(a.d_model >= 4 && a.d_model % 4 == 0, "act.d_model", "a multiple of 4", a.d_model);
  Require(a.d_model % a.heads == 0, "act.d_model",
          Msg("divisible by act.heads = ", a.heads).c_str(), a.d_model);
  Require(a.ff_dim >= 1, "act.ff_dim", ">= 1", a.ff_dim);
  Require(a.enc_layers >= 1, "act.enc_layers", ">= 1", a.enc_layers);
  Require(a.dec_layers >= 1, "act.dec_layers", ">= 1", a.dec_layers);
  Require(a.cvae_layers >= 1, "act.cvae_layers", ">= 1", a.cvae_layers);
  Require(a.dropout >= 0.0 && a.dropout < 1.0, "act.dropout", "in [0, 1)", a.dropout);
  Require(a.latent_dim >= 1, "act.latent_dim", ">= 1", a.latent_dim);
  Require(a.kl_weight >= 0.0 && std::isfinite(a.kl_weight), "act.kl_weight", ">= 0", a.kl_weight);
  Require(a.ensemble_coeff >= 0.0 && std::isfinite(a.ensemble_coeff), "act.ensemble_coeff", ">= 0",
          a.ensemble_coeff);
  // Ensembling queries a chunk every step, so the queue of executed actions holds one.
  if (a.temporal_ensemble) {
    Require(c.obs.act_horizon == 1, "obs.act_horizon", "1 when act.temporal_ensemble is on",
            c.obs.act_horizon);
  }
}

at::Tensor GeneratorDropout(const at::Tensor& x, double p, at::Generator* gen) {
  if (gen == nullptr || p <= 0.0) return x;
  auto keep = at::empty(x.sizes(), at::TensorOptions().dtype(x.scalar_type()))
                  .bernoulli_(1.0 - p, *gen)
                  .to(x.device());
  return x * keep * (1.0 / (1.0 - p));
}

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

ActAttentionImpl::ActAttentionImpl(int d_model, int heads, double dropout)
    : heads_(heads), dropout_(dropout) {
  q_ = register_module("q", nn::Linear(d_model, d_model));
  k_ = register_module("k", nn::Linear(d_model, d_model));
  v_ = register_module("v", nn::Linear(d_model, d_model));
  out_ = register_module("out", nn::Linear(d_model, d_model));
  // PyTorch's MultiheadAttention: Xavier-uniform projections, zero biases.
  torch::NoGradGuard no_grad;
  for (auto* l : {&q_, &k_, &v_, &out_}) {
    nn::init::xavier_uniform_((*l)->weight);
    nn::init::zeros_((*l)->bias);
  }
}

at::Tensor ActAttentionImpl::forward(const at::Tensor& query, const at::Tensor& key,
                                     const at::Tensor& value, at::Generator* gen) {
  const int64_t b = query.size(0), lq = query.size(1), lk = key.size(1), d = query.size(2);
  const int64_t dh = d / heads_;
  auto split = [&](const at::Tensor& x, int64_t len) {
    return x.view({b, len, heads_, dh}).transpose(1, 2);  // [B, H, L, dh]
  };
  auto q = split(q_->forward(query), lq) * (1.0 / std::sqrt(static_cast<double>(dh)));
  auto k = split(k_->forward(key), lk), v = split(v_->forward(value), lk);
  auto attn = at::softmax(at::matmul(q, k.transpose(-2, -1)), -1);
  attn = GeneratorDropout(attn, dropout_, gen);
  auto out = at::matmul(attn, v).transpose(1, 2).reshape({b, lq, d});
  return out_->forward(out);
}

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

// ---------------------------------------------------------------------------------------------
// Temporal ensembling.

void TemporalEnsembler::Reset() {
  step_ = 0;
  chunks_.clear();
}

std::vector<double> TemporalEnsembler::Weights(int n, double coeff) {
  std::vector<double> w(n);
  double sum = 0.0;
  for (int i = 0; i < n; ++i) sum += (w[i] = std::exp(-coeff * i));
  for (double& v : w) v /= sum;
  return w;
}

at::Tensor TemporalEnsembler::Add(const at::Tensor& chunk) {
  chunks_.emplace_back(step_, chunk);
  const int64_t horizon = chunk.size(1);
  while (step_ - chunks_.front().first >= horizon) chunks_.pop_front();
  const auto w = Weights(static_cast<int>(chunks_.size()), coeff_);
  at::Tensor action;
  for (size_t i = 0; i < chunks_.size(); ++i) {
    auto term = chunks_[i].second.select(1, step_ - chunks_[i].first) * w[i];
    action = action.defined() ? action + term : term;
  }
  ++step_;
  return action;
}

// ---------------------------------------------------------------------------------------------
// The policy.

ActPolicy::ActPolicy(const PolicyConfig& config, const at::Device& device)
    : Policy(config, device), ensembler_(config.act.ensemble_coeff) {
  net_ = ActNet(config_);
  net_->backbone()->SetChannelsLast(config_.train.channels_last);
  net_->to(device_);
}

void ActPolicy::Reset(int batch) {
  Policy::Reset(batch);
  ensembler_.Reset();
}

at::Tensor ActPolicy::PredictChunk(const ObsWindow& window, Generators& gens) {
  (void)gens;  // z = 0 and no dropout: nothing is drawn
  MTP_CHECK(normalizer_.defined(), "PredictChunk before the normaliser was set");
  return RunInference([&] {
    const at::Tensor& state = window.state;
    const int64_t b = window.rgb.size(0);
    const int n_obs = config_.obs.n_obs_steps;
    if (state.dim() != 3 || state.size(0) != b || state.size(1) != n_obs ||
        state.size(2) != config_.state_dim) {
      throw InputError(Msg("observation window state has shape ", state.sizes(), ", expected [", b,
                           ", ", n_obs, ", ", config_.state_dim, "]"));
    }
    ScopedStage chunk_stage(stage_times_, "chunk");
    ActImageTokens tokens;
    {
      ScopedStage s(stage_times_, "spatial_encoder");
      tokens = net_->EncodeImages(PrepareEvalImages(window.rgb));
    }
    ScopedStage s(stage_times_, "transformer");
    auto current =
        normalizer_.NormalizeState(state.select(1, n_obs - 1).to(device_, at::kFloat).contiguous());
    auto latent = at::zeros({b, config_.act.latent_dim}, current.options());
    return normalizer_.UnnormalizeAction(net_->Decode(tokens, current, latent, nullptr));
  });
}

at::Tensor ActPolicy::PredictFromHistory(const ObsWindow& window, Generators& gens) {
  auto chunk = PredictChunk(window, gens);
  if (!config_.act.temporal_ensemble) return chunk;
  // The executed slice starts at n_obs - 1; the ensemble replaces that one executed action.
  const int64_t first = config_.obs.n_obs_steps - 1;
  auto future = chunk.slice(1, first);
  chunk = chunk.clone();
  chunk.select(1, first).copy_(ensembler_.Add(future));
  return chunk;
}

LossOutput ActPolicy::ComputeLoss(const Batch& batch, at::Generator& gen) {
  MTP_CHECK(normalizer_.defined(), "ComputeLoss before the normaliser was set");
  CheckBatch(batch);
  const int n_obs = config_.obs.n_obs_steps;
  auto images = ImagesToFloat(batch.rgb.to(device_));
  auto state = normalizer_.NormalizeState(batch.state.to(device_).select(1, n_obs - 1));
  auto actions = normalizer_.NormalizeAction(batch.action.to(device_));
  at::Generator* dropout_gen = net_->is_training() ? &gen : nullptr;
  auto [mu, logvar] = net_->Posterior(state, actions, dropout_gen);
  auto latent = mu + (0.5 * logvar).exp() * NoiseLike(mu, gen);
  auto pred = net_->Decode(net_->EncodeImages(images), state, latent, dropout_gen);
  auto l1 = (pred - actions).abs().mean();
  auto kl = KlDivergence(mu, logvar);
  LossOutput out;
  out.loss = l1 + config_.act.kl_weight * kl;
  out.metrics["loss"] = out.loss.item<double>();
  out.metrics["l1"] = l1.item<double>();
  out.metrics["kl"] = kl.item<double>();
  return out;
}

}  // namespace mtp::policy
