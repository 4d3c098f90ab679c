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

void Policy::Reset(int batch) {
  MTP_CHECK(batch >= 1, "Reset with batch ", batch);
  batch_ = batch;
  chunks_ = 0;
  rgb_history_.clear();
  state_history_.clear();
  action_queue_.clear();
}

at::Tensor Policy::PredictChunk(const at::Tensor& rgb, const at::Tensor& state,
                                at::Generator& gen) {
  Generators gens{gen};
  return PredictChunk(ObsWindow{rgb, state, {}}, gens);
}

at::Tensor Policy::SelectAction(const Observation& obs, at::Generator& gen) {
  MTP_CHECK(batch_ == 1, "SelectAction on a policy reset for a batch of ", batch_);
  Generators gens{gen};
  return SelectActions({obs}, gens)[0];
}

at::Tensor Policy::SelectActions(const std::vector<Observation>& obs, Generators& gens) {
  const int n_obs = config_.obs.n_obs_steps;
  if (static_cast<int>(obs.size()) != batch_) {
    throw InputError(Msg("SelectActions got ", obs.size(), " observations for ", batch_,
                         " episodes (Reset(batch) sets the batch)"));
  }
  MTP_CHECK(gens.size() == 1 || static_cast<int>(gens.size()) == batch_, gens.size(),
            " generators for ", batch_, " episodes");
  std::vector<at::Tensor> rgbs, states;
  for (const auto& o : obs) {
    auto state = o.state.to(at::kFloat).reshape({-1});
    if (state.size(0) != config_.state_dim) {
      throw InputError(Msg("observation state has ", state.size(0), " values, the policy expects ",
                           config_.state_dim));
    }
    rgbs.push_back(HwcToChw(o.rgb).contiguous());
    states.push_back(state);
  }
  auto rgb = at::stack(rgbs), state = at::stack(states);
  const int repeat = rgb_history_.empty() ? n_obs : 1;  // history before t=0 repeats t=0
  for (int i = 0; i < repeat; ++i) {
    rgb_history_.push_back(rgb);
    state_history_.push_back(state);
  }
  while (static_cast<int>(rgb_history_.size()) > n_obs) {
    rgb_history_.pop_front();
    state_history_.pop_front();
  }
  Observe(obs);
  if (action_queue_.empty()) {
    ObsWindow window;
    window.rgb = at::stack(std::vector<at::Tensor>(rgb_history_.begin(), rgb_history_.end()), 1);
    window.state =
        at::stack(std::vector<at::Tensor>(state_history_.begin(), state_history_.end()), 1);
    auto chunk = PredictFromHistory(window, gens).to(at::kCPU);
    ++chunks_;
    for (int i = 0; i < config_.obs.act_horizon; ++i) {
      action_queue_.push_back(chunk.select(1, n_obs - 1 + i).contiguous());
    }
  }
  auto action = action_queue_.front();
  action_queue_.pop_front();
  return action;
}

at::Tensor Policy::SampleHead(bool flow_matching, const DdpmSchedule& schedule,
                              const Denoiser& denoiser, int64_t b, Generators& gens) const {
  const auto& c = config_;
  const std::vector<int64_t> shape = {b, c.obs.pred_horizon, c.action_dim};
  const auto options = at::TensorOptions().device(device_).dtype(at::kFloat);
  if (flow_matching) {
    return SampleFlowEuler(denoiser, shape, options, c.flow_matching.n_steps,
                           c.flow_matching.time_scale, gens);
  }
  if (c.diffusion.sampler == "ddim") {
    return SampleDdim(schedule, denoiser, shape, options, c.diffusion.ddim_steps,
                      c.diffusion.ddim_eta, gens, c.diffusion.clip_sample);
  }
  return SampleDdpm(schedule, denoiser, shape, options, gens, c.diffusion.clip_sample);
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

}  // namespace mtp::policy
