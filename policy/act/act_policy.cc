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
