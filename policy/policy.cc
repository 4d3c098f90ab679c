#include "policy/policy.h"

#include <ATen/ATen.h>
#include <torch/nn/functional/loss.h>

#include "common/error.h"

namespace mtp::policy {

Policy::Policy(PolicyConfig config, const at::Device& device)
    : config_(std::move(config)), device_(device) {
  config_.Validate(/*need_dims=*/true);
}

void Policy::set_normalizer(const MinMaxNormalizer& normalizer) {
  MTP_CHECK(normalizer.state_min.numel() == config_.state_dim &&
                normalizer.action_min.numel() == config_.action_dim,
            "normaliser sizes do not match the config");
  normalizer_ = normalizer.To(device_);
}

void Policy::Reset() {
  rgb_history_.clear();
  state_history_.clear();
  action_queue_.clear();
}

at::Tensor Policy::SelectAction(const Observation& obs, at::Generator& gen) {
  const int n_obs = config_.obs.n_obs_steps;
  auto rgb = HwcToChw(obs.rgb).contiguous();
  auto state = obs.state.to(at::kFloat).reshape({-1});
  if (state.size(0) != config_.state_dim) {
    throw InputError(Msg("observation state has ", state.size(0), " values, the policy expects ",
                         config_.state_dim));
  }
  if (rgb_history_.empty()) {
    for (int i = 0; i < n_obs; ++i) {  // history before t=0 repeats the first observation
      rgb_history_.push_back(rgb);
      state_history_.push_back(state);
    }
  } else {
    rgb_history_.push_back(rgb);
    state_history_.push_back(state);
  }
  while (static_cast<int>(rgb_history_.size()) > n_obs) {
    rgb_history_.pop_front();
    state_history_.pop_front();
  }
  if (action_queue_.empty()) {
    auto rgb_window = at::stack(std::vector<at::Tensor>(rgb_history_.begin(), rgb_history_.end()))
                          .unsqueeze(0);
    auto state_window =
        at::stack(std::vector<at::Tensor>(state_history_.begin(), state_history_.end()))
            .unsqueeze(0);
    auto chunk = PredictChunk(rgb_window, state_window, gen)[0].to(at::kCPU);
    for (int i = 0; i < config_.obs.act_horizon; ++i) action_queue_.push_back(chunk[n_obs - 1 + i]);
  }
  auto action = action_queue_.front();
  action_queue_.pop_front();
  return action;
}

void Policy::CheckBatch(const Batch& batch) const {
  const int64_t b = batch.rgb.size(0);
  const int n_obs = config_.obs.n_obs_steps, crop = config_.obs.CropSize();
  const bool shapes_ok =
      batch.rgb.dim() == 5 && batch.rgb.size(1) == n_obs && batch.rgb.size(2) == 3 &&
      batch.rgb.size(3) == crop && batch.rgb.size(4) == crop &&
      batch.state.sizes() == at::IntArrayRef({b, n_obs, config_.state_dim}) &&
      batch.action.sizes() == at::IntArrayRef({b, config_.obs.pred_horizon, config_.action_dim});
  if (!shapes_ok) {
    throw InputError(Msg("training batch has shapes rgb ", batch.rgb.sizes(), " state ",
                         batch.state.sizes(), " action ", batch.action.sizes(),
                         "; the policy expects [B, ", n_obs, ", 3, ", crop, ", ", crop, "], [B, ",
                         n_obs, ", ", config_.state_dim, "], [B, ", config_.obs.pred_horizon, ", ",
                         config_.action_dim, "]"));
  }
  if (!at::isfinite(batch.state).all().item<bool>()) {
    throw InputError("training batch has a non-finite (NaN or inf) agent state");
  }
  if (!at::isfinite(batch.action).all().item<bool>()) {
    throw InputError("training batch has a non-finite (NaN or inf) action");
  }
}

at::Tensor Policy::PrepareEvalImages(const at::Tensor& rgb) const {
  if (rgb.dim() != 5 || rgb.size(1) != config_.obs.n_obs_steps || rgb.size(2) != 3) {
    throw InputError(Msg("observation window rgb has shape ", rgb.sizes(), ", expected [B, ",
                         config_.obs.n_obs_steps, ", 3, H, W]"));
  }
  const int64_t b = rgb.size(0), n = rgb.size(1);
  // contiguous(): an expanded (stride-0) window must take the same kernels as a stacked one.
  auto frames = ResizeFrames(rgb.flatten(0, 1).to(device_).contiguous(), config_.obs.image_size);
  frames = CentreCrop(frames, config_.obs.CropSize());
  return ImagesToFloat(frames).contiguous().reshape({b, n, 3, frames.size(-2), frames.size(-1)});
}

// ---------------------------------------------------------------------------------------------

UnetPolicy::UnetPolicy(const PolicyConfig& config, const at::Device& device, Objective objective)
    : Policy(config, device), objective_(objective) {
  net_ = ObsUnetNet(config_);
  net_->encoder()->SetChannelsLast(config_.train.channels_last);
  net_->to(device_);
  schedule_ = DdpmSchedule::SquaredCosine(config_.diffusion.train_steps);
}

at::Tensor UnetPolicy::PredictChunk(const at::Tensor& rgb, const at::Tensor& state,
                                    at::Generator& gen) {
  MTP_CHECK(normalizer_.defined(), "PredictChunk before the normaliser was set");
  at::NoGradGuard no_grad;
  const int64_t b = rgb.size(0);
  if (state.dim() != 3 || state.size(0) != b || state.size(1) != config_.obs.n_obs_steps ||
      state.size(2) != config_.state_dim) {
    throw InputError(Msg("observation window state has shape ", state.sizes(), ", expected [", b,
                         ", ", config_.obs.n_obs_steps, ", ", config_.state_dim, "]"));
  }
  auto images = PrepareEvalImages(rgb);
  auto obs = net_->EncodeObs(images, normalizer_.NormalizeState(state.to(device_, at::kFloat).contiguous()));
  Denoiser denoiser = [&](const at::Tensor& x, const at::Tensor& t) {
    return net_->forward(x, t, obs);
  };
  const std::vector<int64_t> shape = {b, config_.obs.pred_horizon, config_.action_dim};
  const auto options = at::TensorOptions().device(device_).dtype(at::kFloat);
  at::Tensor x;
  if (objective_ == Objective::kFlowMatching) {
    x = SampleFlowEuler(denoiser, shape, options, config_.flow.n_steps, config_.flow.time_scale,
                        gen);
  } else if (config_.diffusion.sampler == "ddim") {
    x = SampleDdim(schedule_, denoiser, shape, options, config_.diffusion.ddim_steps,
                   config_.diffusion.ddim_eta, gen, config_.diffusion.clip_sample);
  } else {
    x = SampleDdpm(schedule_, denoiser, shape, options, gen, config_.diffusion.clip_sample);
  }
  return normalizer_.UnnormalizeAction(x);
}

LossOutput UnetPolicy::ComputeLoss(const Batch& batch, at::Generator& gen) {
  MTP_CHECK(normalizer_.defined(), "ComputeLoss before the normaliser was set");
  CheckBatch(batch);
  auto images = ImagesToFloat(batch.rgb.to(device_));
  auto state = normalizer_.NormalizeState(batch.state.to(device_));
  auto actions = normalizer_.NormalizeAction(batch.action.to(device_));
  auto obs = net_->EncodeObs(images, state);
  LossOutput out;
  if (objective_ == Objective::kFlowMatching) {
    auto pair = MakeFlowMatchingPair(actions, config_.flow.time_scale, gen);
    out.loss = at::mse_loss(net_->forward(pair.z_t, pair.time, obs), pair.target);
  } else {
    auto noise = NoiseLike(actions, gen);
    auto t = at::randint(0, schedule_.steps, {actions.size(0)}, gen,
                         at::TensorOptions().dtype(at::kLong));
    auto noisy = AddNoise(schedule_, actions, noise, t);
    out.loss = at::mse_loss(net_->forward(noisy, t.to(device_, at::kFloat), obs), noise);
  }
  out.metrics["loss"] = out.loss.item<double>();
  return out;
}

}  // namespace mtp::policy
