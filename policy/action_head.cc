#include "policy/action_head.h"

#include <ATen/ATen.h>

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

}  // namespace mtp::policy
