#include "policy/action_head.h"

#include <ATen/ATen.h>

#include <memory>

namespace mtp::policy {

at::Tensor ActionHeadLoss(bool flow_matching, const DdpmSchedule& schedule, double time_scale,
                          const at::Tensor& actions, const Denoiser& net, at::Generator& gen) {
  if (flow_matching) {
    auto pair = MakeFlowMatchingPair(actions, time_scale, gen);
    return at::mse_loss(net(pair.z_t, pair.time), pair.target);
  }
  auto noise = NoiseLike(actions, gen);
  auto steps =
      at::randint(0, schedule.steps, {actions.size(0)}, gen, at::TensorOptions().dtype(at::kLong));
  auto noisy = AddNoise(schedule, actions, noise, steps);
  return at::mse_loss(net(noisy, steps.to(actions.device(), at::kFloat)), noise);
}

Denoiser UnetDenoiser(const ConditionalUnet1D& unet, const at::Tensor& global_cond,
                      bool cache_global_film, StageTimes* stage_times) {
  // The Impl pointer: the holder's operator-> is const in a non-mutable lambda.
  std::shared_ptr<ConditionalUnet1DImpl> net = unet.ptr();
  if (!cache_global_film) {
    return [net, global_cond, stage_times](const at::Tensor& x, const at::Tensor& t) {
      ScopedStage s(stage_times, "sampler_step");
      return net->forward(x, t, global_cond);
    };
  }
  auto cond = std::make_shared<UnetCondition>(net->PrepareCondition(global_cond));
  return [net, cond, stage_times](const at::Tensor& x, const at::Tensor& t) {
    ScopedStage s(stage_times, "sampler_step");
    return net->ForwardPrepared(x, t, *cond);
  };
}

}  // namespace mtp::policy
