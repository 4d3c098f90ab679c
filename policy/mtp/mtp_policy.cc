#include "policy/mtp/mtp_policy.h"

#include <ATen/ATen.h>
#include <torch/nn/functional/loss.h>

#include "common/config.h"
#include "common/error.h"
#include "policy/action_head.h"
#include "policy/flow_input.h"
#include "policy/inference_guard.h"
#include "policy/unet/unet_policy.h"

namespace mtp::policy {

MtpPolicy::MtpPolicy(const PolicyConfig& config, const at::Device& device)
    : Policy(config, device) {
  net_ = MtpNet(config_);
  net_->spatial_encoder()->SetChannelsLast(config_.train.channels_last);
  net_->flow_encoder()->SetChannelsLast(config_.train.channels_last);
  net_->to(device_);
  schedule_ = DdpmSchedule::SquaredCosine(config_.diffusion.train_steps);
}

void MtpPolicy::Reset(int batch) {
  Policy::Reset(batch);
  rings_.clear();
  steps_seen_ = 0;
  flow_window_ = at::Tensor();
  token_window_ = at::Tensor();
}

at::Tensor MtpPolicy::NextFlows(const std::vector<Observation>& obs, bool first) {
  ScopedStage stage(stage_times_, "flow");
  const auto& of = config_.optical_flow;
  const int size = config_.obs.image_size, crop = config_.obs.CropSize();
  const int64_t b = static_cast<int64_t>(obs.size());
  if (first) return at::zeros({b, 2, crop, crop}, at::kFloat);
  std::vector<at::Tensor> flows;
  for (int64_t i = 0; i < b; ++i) {
    cv::Mat f;
    if (of.ground_truth()) {
      if (!obs[i].flow.defined()) {
        throw InputError(Msg("policy ", config_.policy,
                             " uses ground-truth flow (optical_flow.method gt): every "
                             "observation after the first needs Observation::flow"));
      }
      f = ResizeGroundTruthFlow(obs[i].flow, size);
    } else {
      auto frame = ResizeFrames(HwcToChw(obs[i].rgb).unsqueeze(0).contiguous(), size)[0];
      rings_[i]->Push(ChwFrameToMat(frame));
      f = rings_[i]->flow(of.steps - 1);
    }
    flows.push_back(CentreCrop(FlowToTensor(f, of.clip_px), crop));
  }
  return at::stack(flows).contiguous();
}

void MtpPolicy::Observe(const std::vector<Observation>& obs) {
  const auto& of = config_.optical_flow;
  const bool first = steps_seen_++ == 0;
  if (first && !of.ground_truth()) {
    rings_.clear();
    for (const auto& o : obs) {
      auto frame =
          ResizeFrames(HwcToChw(o.rgb).unsqueeze(0).contiguous(), config_.obs.image_size)[0];
      rings_.push_back(std::make_unique<flow::FlowRingBuffer>(
          flow::MakeFlowEstimator(of.EstimatorConfig()), of.steps));
      rings_.back()->Reset(ChwFrameToMat(frame));
    }
  }
  auto flows = NextFlows(obs, first);  // [B, 2, c, c]
  const int64_t t = of.steps;
  if (first) {
    // The missing history repeats the first frame: T zero flows.
    flow_window_ = flows.unsqueeze(1).expand({-1, t, -1, -1, -1}).contiguous();
  } else {
    flow_window_ = at::cat({flow_window_.narrow(1, 1, t - 1), flows.unsqueeze(1)}, 1);
  }
  if (!config_.mtp.cache_flow_features) return;
  InferenceScope guard;
  ScopedStage stage(stage_times_, "flow_encoder");
  auto tokens = net_->EncodeFlows(flows.to(device_)).unsqueeze(1);  // one encoding per new flow
  if (first) {
    token_window_ = tokens.expand({-1, t, -1}).contiguous();
  } else {
    token_window_ = at::cat({token_window_.narrow(1, 1, t - 1), tokens}, 1);
  }
}

at::Tensor MtpPolicy::PredictFromHistory(const ObsWindow& window, Generators& gens) {
  ObsWindow w = window;
  w.flow = flow_window_;
  return RunInference([&] {
    return Predict(w, config_.mtp.cache_flow_features ? token_window_ : at::Tensor(), gens);
  });
}

at::Tensor MtpPolicy::PredictChunk(const ObsWindow& window, Generators& gens) {
  return RunInference([&] { return Predict(window, at::Tensor(), gens); });
}

at::Tensor MtpPolicy::Predict(const ObsWindow& window, const at::Tensor& tokens_in,
                              Generators& gens) {
  MTP_CHECK(normalizer_.defined(), "PredictChunk before the normaliser was set");
  const auto& c = config_;
  const int64_t b = window.rgb.size(0), t = c.optical_flow.steps, crop = c.obs.CropSize();
  if (window.state.dim() != 3 || window.state.size(0) != b ||
      window.state.size(1) != c.obs.n_obs_steps || window.state.size(2) != c.state_dim) {
    throw InputError(Msg("observation window state has shape ", window.state.sizes(),
                         ", expected [", b, ", ", c.obs.n_obs_steps, ", ", c.state_dim, "]"));
  }
  if (!window.flow.defined() || window.flow.sizes() != at::IntArrayRef({b, t, 2, crop, crop})) {
    throw InputError(Msg("policy ", c.policy, " needs the observation window's flow [", b, ", ", t,
                         ", 2, ", crop, ", ", crop, "], got ",
                         window.flow.defined() ? Msg(window.flow.sizes()) : "none"));
  }
  ScopedStage chunk_stage(stage_times_, "chunk");
  at::Tensor spatial, tokens = tokens_in, cond;
  {
    ScopedStage s(stage_times_, "spatial_encoder");
    auto images = PrepareEvalImages(window.rgb).select(1, -1);
    spatial = net_->EncodeSpatial(images);
  }
  if (!tokens.defined()) {
    ScopedStage s(stage_times_, "flow_encoder");
    auto flows = window.flow.to(device_, at::kFloat).flatten(0, 1).contiguous();
    tokens = net_->EncodeFlows(flows).view({b, t, -1});
  }
  {
    ScopedStage s(stage_times_, "tempoformer");
    auto state =
        normalizer_.NormalizeState(window.state.select(1, -1).to(device_, at::kFloat).contiguous());
    cond = net_->Condition(spatial, tokens, state);
  }
  Denoiser denoiser = UnetDenoiser(net_->unet(), cond, c.unet.cache_global_film, stage_times_);
  return normalizer_.UnnormalizeAction(
      SampleHead(c.mtp.head == "flow_matching", schedule_, denoiser, b, gens));
}

LossOutput MtpPolicy::ComputeLoss(const Batch& batch, at::Generator& gen) {
  MTP_CHECK(normalizer_.defined(), "ComputeLoss before the normaliser was set");
  CheckBatch(batch);
  const auto& c = config_;
  const int64_t b = batch.rgb.size(0), t = c.optical_flow.steps, crop = c.obs.CropSize();
  if (!batch.flow.defined() || batch.flow.sizes() != at::IntArrayRef({b, t, 2, crop, crop})) {
    throw InputError(Msg("training batch for ", c.policy, " needs flow [", b, ", ", t, ", 2, ",
                         crop, ", ", crop, "], got ",
                         batch.flow.defined() ? Msg(batch.flow.sizes()) : "none"));
  }
  if (!at::isfinite(batch.flow).all().item<bool>()) {
    throw InputError("training batch has a non-finite (NaN or inf) optical flow");
  }
  auto images = ImagesToFloat(batch.rgb.select(1, -1).to(device_));
  auto state = normalizer_.NormalizeState(batch.state.select(1, -1).to(device_));
  auto actions = normalizer_.NormalizeAction(batch.action.to(device_));
  auto spatial = net_->EncodeSpatial(images);
  auto tokens = net_->EncodeFlows(batch.flow.to(device_).flatten(0, 1)).view({b, t, -1});
  auto cond = net_->Condition(spatial, tokens, state);
  LossOutput out;
  out.loss = ActionHeadLoss(
      c.mtp.head == "flow_matching", schedule_, c.flow_matching.time_scale, actions,
      [&](const at::Tensor& x, const at::Tensor& time) { return net_->forward(x, time, cond); },
      gen);
  out.metrics["loss"] = out.loss.item<double>();
  return out;
}

}  // namespace mtp::policy
