#include "policy/optical_flow.h"

#include <algorithm>

#include "common/config.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "flow/estimator.h"

namespace mtp::policy {

std::vector<std::string> OpticalFlowMethods() {
  auto methods = flow::FlowMethods();
  methods.push_back("gt");
  return methods;
}

void OpticalFlowConfig::Describe(ConfigFields* f) {
  f->Add("method", &method);
  f->Add("steps", &steps);
  f->Add("clip_px", &clip_px);
  f->Section("tvl1", &estimator.tvl1);
  f->Section("dis", &estimator.dis);
  f->Section("farneback", &estimator.farneback);
  f->Section("fast", &estimator.fast);
}

void OpticalFlowConfig::Validate(const std::string& where) const {
  const auto methods = OpticalFlowMethods();
  if (std::find(methods.begin(), methods.end(), method) == methods.end()) {
    throw InputError(Msg("config key '", where, ".method' must be one of ", JoinNames(methods),
                         ", got '", method, "'"));
  }
  Require(steps >= 1 && steps <= 64, where + ".steps", "in [1, 64]", steps);
  Require(clip_px > 0.0, where + ".clip_px", "> 0", clip_px);
  if (!ground_truth()) EstimatorConfig().Validate(where);
}

flow::FlowConfig OpticalFlowConfig::EstimatorConfig() const {
  MTP_CHECK(!ground_truth(), "the gt optical-flow method has no estimator");
  flow::FlowConfig c = estimator;
  c.method = method;
  return c;
}

}  // namespace mtp::policy
