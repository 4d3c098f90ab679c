// The autograd guard of the policies' inference paths (PredictChunk, the per-step hooks of
// SelectActions). c10::InferenceMode also skips the version-counter and view bookkeeping that
// torch::NoGradGuard keeps, which matters for the many small ops of a batch-1 chunk; both are
// selectable so that they can be measured against each other in one benchmark run
// (docs/policy.md, "Inference latency remedies").
#pragma once

#include <ATen/core/Tensor.h>
#include <ATen/core/grad_mode.h>
#include <c10/core/InferenceMode.h>

#include <optional>
#include <string>
#include <utility>

namespace mtp::policy {

enum class InferenceGuard { kNoGrad, kInferenceMode };

// The process-wide choice (default: kInferenceMode, the faster one measured). Not meant to be
// changed while a policy predicts on another thread.
void SetInferenceGuard(InferenceGuard guard);
InferenceGuard GetInferenceGuard();
// "nograd" | "inference".
std::string InferenceGuardName(InferenceGuard guard);
// Parses InferenceGuardName()'s names; anything else is an InputError.
InferenceGuard ParseInferenceGuard(const std::string& name);

// RAII: the selected guard for the current scope.
class InferenceScope {
 public:
  InferenceScope();
  InferenceScope(const InferenceScope&) = delete;
  InferenceScope& operator=(const InferenceScope&) = delete;

 private:
  std::optional<c10::InferenceMode> inference_;
  std::optional<at::NoGradGuard> no_grad_;
};

// Runs `f` (returning a tensor) under the selected guard and returns its result as an ordinary
// tensor: an inference tensor cannot be modified in place outside InferenceMode, and callers
// (the evaluation runner, tests) may do that with the actions they get, so it is cloned once
// outside the guard (a [B, H, A] chunk: negligible).
template <class F>
at::Tensor RunInference(F&& f) {
  at::Tensor out;
  {
    InferenceScope scope;
    out = std::forward<F>(f)();
  }
  return out.defined() && out.is_inference() ? out.clone() : out;
}

}  // namespace mtp::policy
