// The network modules several families share: the image encoders ("resnet18", "small") ending
// in a spatial softmax, the time embedding and fp32 normalisation layers. The U-Net lives in
// policy/unet/unet_net.h, MTP's modules in policy/mtp/mtp_net.h, ACT's in policy/act/act_net.h.
// Every module is device-agnostic: it lives wherever Module::to() puts it.
#pragma once

#include <ATen/core/Generator.h>
#include <torch/nn/module.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/normalization.h>

#include <vector>

#include "policy/config.h"

namespace mtp::policy {

// Sinusoidal embedding of a [B] tensor of (possibly fractional) time values -> [B, dim]:
// [sin(t w_0..w_{h-1}), cos(t w_0..w_{h-1})], w_i = exp(-ln(10000) i / (h - 1)), h = dim / 2.
torch::Tensor SinusoidalEmbedding(const torch::Tensor& t, int dim);

// Spatial softmax (robomimic / Diffusion Policy): a 1x1 conv to K keypoint maps, a softmax over
// the H x W positions of each map, and the expected (x, y) in [-1, 1]: [N, C, H, W] -> [N, 2K],
// laid out (x_0, y_0, x_1, y_1, ...).
class SpatialSoftmaxImpl : public torch::nn::Module {
 public:
  SpatialSoftmaxImpl(int in_channels, int num_keypoints);
  torch::Tensor forward(const torch::Tensor& features);

 private:
  torch::nn::Conv2d keypoints_{nullptr};
};
TORCH_MODULE(SpatialSoftmax);

// Image encoder: trunk (ResNet18 layout or the small conv net, GroupNorm everywhere) ->
// spatial softmax -> Linear to feature_dim. Input [N, in_channels, H, W] float in [-1, 1]
// (any H, W >= 16), output [N, feature_dim].
class ImageEncoderImpl : public torch::nn::Module {
 public:
  // With `feature_map_only` the spatial softmax and head are not built (ACT reads the trunk's
  // feature map as tokens); forward() then must not be called.
  explicit ImageEncoderImpl(const EncoderConfig& config, bool feature_map_only = false);
  torch::Tensor forward(torch::Tensor images);
  // The trunk's output [N, trunk_channels(), h, w] before the spatial softmax (h = ceil(H / 32)
  // for resnet18, H halved once per `channels` entry for "small").
  torch::Tensor FeatureMap(torch::Tensor images);
  int trunk_channels() const { return trunk_channels_; }
  // Keep activations in NHWC (channels-last) memory format; converts the conv weights too.
  void SetChannelsLast(bool on);
  int feature_dim() const { return feature_dim_; }

 private:
  torch::nn::Sequential trunk_{nullptr};
  SpatialSoftmax pool_{nullptr};
  torch::nn::Linear head_{nullptr};
  int feature_dim_ = 0;
  int trunk_channels_ = 0;
  bool channels_last_ = false;
};
TORCH_MODULE(ImageEncoder);

// GroupNorm computed in fp32 whatever its input's type: libtorch 1.13 has no bf16 CPU kernel for
// it, so under bf16 autocast (train.precision: bf16) its input is cast up; fp32 input is as is.
class GroupNormF32Impl : public torch::nn::GroupNormImpl {
 public:
  using torch::nn::GroupNormImpl::GroupNormImpl;
  torch::Tensor forward(const torch::Tensor& x);
};
TORCH_MODULE(GroupNormF32);

// LayerNorm the same way (libtorch 1.13's CPU kernel takes no bf16 input beside fp32 weights).
class LayerNormF32Impl : public torch::nn::LayerNormImpl {
 public:
  using torch::nn::LayerNormImpl::LayerNormImpl;
  torch::Tensor forward(const torch::Tensor& x);
};
TORCH_MODULE(LayerNormF32);

// Inverted dropout whose mask is drawn on the CPU from `gen` (null or p = 0: identity), so a
// training run's randomness comes from its own generator only (exact resume).
at::Tensor GeneratorDropout(const at::Tensor& x, double p, at::Generator* gen);

// Multi-head attention in PyTorch's layout (q, k, v and output projections, registered as "q",
// "k", "v", "out"), written out: libtorch 1.13's MultiheadAttention is sequence-first and returns
// weights nobody reads. Queries [B, Lq, D], keys and values [B, Lk, D] -> [B, Lq, D]. The two
// conventions its users were trained with are options, so each keeps its weights and results.
struct AttentionOptions {
  int d_model = 64;
  int heads = 1;         // d_model must be a multiple
  double dropout = 0.0;  // on the attention weights
  // PyTorch MultiheadAttention's initialisation: Xavier-uniform projections, zero biases (ACT).
  // Off: libtorch's Linear defaults (MTP).
  bool xavier_init = false;
  // 1 / sqrt(d_head) applied to the projected queries before the product (ACT, as PyTorch);
  // off: to the product (MTP).
  bool scale_queries = false;
  // Dropout masks drawn from the generator forward() is given, and none without one, whatever
  // the module's mode (ACT: a training run's randomness is its own generator's). Off: from
  // libtorch's default generator in training mode (MTP).
  bool generator_dropout = false;
};
class MultiHeadAttentionImpl : public torch::nn::Module {
 public:
  explicit MultiHeadAttentionImpl(const AttentionOptions& options);
  // Dropout on the attention weights as AttentionOptions::generator_dropout says (`gen` is
  // read only with it).
  at::Tensor forward(const at::Tensor& query, const at::Tensor& key, const at::Tensor& value,
                     at::Generator* gen = nullptr);

 private:
  torch::nn::Linear q_{nullptr}, k_{nullptr}, v_{nullptr}, out_{nullptr};
  AttentionOptions options_;
};
TORCH_MODULE(MultiHeadAttention);

// Number of scalar parameters of a module (all registered parameters, recursively).
int64_t CountParameters(const torch::nn::Module& module);

}  // namespace mtp::policy
