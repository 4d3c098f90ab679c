#include "policy/unet/unet_policy.h"

#include <ATen/ATen.h>
#include <torch/nn/functional/loss.h>

#include "common/config.h"
#include "common/error.h"
#include "policy/action_head.h"
#include "policy/inference_guard.h"

namespace mtp::policy {

UnetPolicy::UnetPolicy(const PolicyConfig& config, const at::Device& device, Objective objective)
    : Policy(config, device), objective_(objective) {
  net_ = ObsUnetNet(config_);
  net_->encoder()->SetChannelsLast(config_.train.channels_last);
  net_->to(device_);
  schedule_ = DdpmSchedule::SquaredCosine(config_.diffusion.train_steps);
}

at::Tensor UnetPolicy::PredictChunk(const ObsWindow& window, Generators& gen) {
  MTP_CHECK(normalizer_.defined(), "PredictChunk before the normaliser was set");
  return RunInference([&] {
    const at::Tensor& rgb = window.rgb;
    const at::Tensor& state = window.state;
    const int64_t b = rgb.size(0);
    if (state.dim() != 3 || state.size(0) != b || state.size(1) != config_.obs.n_obs_steps ||
        state.size(2) != config_.state_dim) {
      throw InputError(Msg("observation window state has shape ", state.sizes(), ", expected [", b,
                           ", ", config_.obs.n_obs_steps, ", ", config_.state_dim, "]"));
    }
    ScopedStage chunk_stage(stage_times_, "chunk");
    at::Tensor obs;
    {
      ScopedStage s(stage_times_, "spatial_encoder");
      auto images = PrepareEvalImages(rgb);
      obs = net_->EncodeObs(images,
                            normalizer_.NormalizeState(state.to(device_, at::kFloat).contiguous()));
    }
    Denoiser denoiser =
        UnetDenoiser(net_->unet(), obs, config_.unet.cache_global_film, stage_times_);
    return normalizer_.UnnormalizeAction(
        SampleHead(objective_ == Objective::kFlowMatching, schedule_, denoiser, b, gen));
  });
}

LossOutput UnetPolicy::ComputeLoss(const Batch& batch, at::Generator& gen) {
  MTP_CHECK(normalizer_.defined(), "ComputeLoss before the normaliser was set");
  CheckBatch(batch);
  auto images = ImagesToFloat(batch.rgb.to(device_));
  auto state = normalizer_.NormalizeState(batch.state.to(device_));
  auto actions = normalizer_.NormalizeAction(batch.action.to(device_));
  auto obs = net_->EncodeObs(images, state);
  LossOutput out;
  out.loss = ActionHeadLoss(
      objective_ == Objective::kFlowMatching, schedule_, config_.flow_matching.time_scale, actions,
      [&](const at::Tensor& x, const at::Tensor& t) { return net_->forward(x, t, obs); }, gen);
  out.metrics["loss"] = out.loss.item<double>();
  return out;
}

}  // namespace mtp::policy
