// Flat parameters: every parameter of a network made a view of one contiguous buffer, and every
// gradient a view of a second one, so that the per-step work over all parameters (gradient
// clipping, AdamW, the EMA, zeroing the gradients) is a few operations on one tensor instead of a
// few per parameter tensor. Elementwise results are the same either way; what it saves is the
// framework's per-operation overhead, which dominates at the cpu preset's sizes (docs/policy.md,
// "Training throughput").
#pragma once

#include <ATen/core/Tensor.h>

#include <vector>

namespace mtp::policy {

struct FlatParameters {
  at::Tensor values;  // [N] the parameters, back to back in `params` order
  at::Tensor grads;   // [N] their gradients (zero until the first backward)
  int64_t numel() const { return values.numel(); }
};

// Copies `params` (each requiring grad, all of one dtype and device) into one buffer and rebinds
// each parameter to its view of it (Tensor::set_data), its gradient to its view of the gradient
// buffer. Loading weights into a parameter afterwards (torch::nn::Module::load rebinds it) breaks
// the link, so flatten after restoring a checkpoint.
FlatParameters Flatten(const std::vector<at::Tensor>& params);

// Whether every parameter still is its view of `flat` (a check for tests and the trainer).
bool IsFlatView(const std::vector<at::Tensor>& params, const FlatParameters& flat);

}  // namespace mtp::policy
