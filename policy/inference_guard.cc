#include "policy/inference_guard.h"

#include <atomic>

#include "common/config_fields.h"
#include "common/error.h"

namespace mtp::policy {
namespace {
std::atomic<InferenceGuard> g_guard{InferenceGuard::kInferenceMode};
}  // namespace

void SetInferenceGuard(InferenceGuard guard) { g_guard.store(guard); }

InferenceGuard GetInferenceGuard() { return g_guard.load(); }

std::string InferenceGuardName(InferenceGuard guard) {
  return guard == InferenceGuard::kInferenceMode ? "inference" : "nograd";
}

InferenceGuard ParseInferenceGuard(const std::string& name) {
  if (name == "inference") return InferenceGuard::kInferenceMode;
  if (name == "nograd") return InferenceGuard::kNoGrad;
  throw InputError(UnknownName("inference guard", name, {"nograd", "inference"}));
}

InferenceScope::InferenceScope() {
  if (GetInferenceGuard() == InferenceGuard::kInferenceMode) {
    inference_.emplace();
  } else {
    no_grad_.emplace();
  }
}

}  // namespace mtp::policy
