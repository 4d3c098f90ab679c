#include "policy/flat_params.h"

#include <ATen/ATen.h>
#include <c10/core/GradMode.h>

#include "common/error.h"

namespace mtp::policy {

FlatParameters Flatten(const std::vector<at::Tensor>& params) {
  MTP_CHECK(!params.empty(), "Flatten: no parameters");
  int64_t total = 0;
  for (const auto& p : params) {
    MTP_CHECK(p.requires_grad(), "Flatten: every parameter must require grad");
    MTP_CHECK(p.scalar_type() == params[0].scalar_type() && p.device() == params[0].device(),
              "Flatten: parameters of different dtypes or devices");
    total += p.numel();
  }
  const auto options = params[0].options().requires_grad(false);
  FlatParameters flat{at::empty({total}, options), at::zeros({total}, options)};
  c10::NoGradGuard no_grad;
  int64_t offset = 0;
  for (auto p : params) {  // a handle: set_data rebinds the shared parameter
    const int64_t n = p.numel();
    at::Tensor value = flat.values.narrow(0, offset, n).view(p.sizes());
    value.copy_(p);
    p.set_data(value);
    p.mutable_grad() = flat.grads.narrow(0, offset, n).view(p.sizes());
    offset += n;
  }
  return flat;
}

bool IsFlatView(const std::vector<at::Tensor>& params, const FlatParameters& flat) {
  const auto* base = static_cast<const char*>(flat.values.data_ptr());
  const auto* gbase = static_cast<const char*>(flat.grads.data_ptr());
  int64_t offset = 0;
  for (const auto& p : params) {
    const int64_t bytes = offset * static_cast<int64_t>(flat.values.element_size());
    if (static_cast<const char*>(p.data_ptr()) != base + bytes) return false;
    if (!p.grad().defined() || static_cast<const char*>(p.grad().data_ptr()) != gbase + bytes)
      return false;
    offset += p.numel();
  }
  return offset == flat.numel();
}

}  // namespace mtp::policy
