#include "policy/networks.h"

#include <ATen/ATen.h>
#include <torch/nn/functional/activation.h>
#include <torch/nn/functional/pooling.h>
#include <torch/nn/init.h>
#include <torch/nn/modules/activation.h>
#include <torch/nn/modules/pooling.h>

#include <cmath>

#include "common/error.h"
#include "policy/op_profile.h"

namespace mtp::policy {
namespace nn = torch::nn;

torch::Tensor SinusoidalEmbedding(const torch::Tensor& t, int dim) {
  const int half = dim / 2;
  const double scale = std::log(10000.0) / (half - 1);
  auto freqs = torch::exp(torch::arange(half, t.options().dtype(torch::kFloat)) * -scale);
  auto args = t.to(torch::kFloat).unsqueeze(1) * freqs.unsqueeze(0);
  return torch::cat({torch::sin(args), torch::cos(args)}, 1);
}

// ---------------------------------------------------------------------------------------------
// Image encoders.

SpatialSoftmaxImpl::SpatialSoftmaxImpl(int in_channels, int num_keypoints) {
  keypoints_ =
      register_module("keypoints", nn::Conv2d(nn::Conv2dOptions(in_channels, num_keypoints, 1)));
}

torch::Tensor SpatialSoftmaxImpl::forward(const torch::Tensor& features) {
  auto maps = keypoints_->forward(features);  // [N, K, H, W]
  const int64_t n = maps.size(0), k = maps.size(1), h = maps.size(2), w = maps.size(3);
  auto attention = torch::softmax(maps.reshape({n, k, h * w}), -1).reshape({n, k, h, w});
  auto opts = maps.options();
  auto xs = torch::linspace(-1.0, 1.0, w, opts);  // column coordinate
  auto ys = torch::linspace(-1.0, 1.0, h, opts);  // row coordinate
  auto ex = (attention.sum(2) * xs).sum(-1);      // [N, K]: marginal over rows, then E[x]
  auto ey = (attention.sum(3) * ys).sum(-1);      // [N, K]
  return torch::stack({ex, ey}, -1).reshape({n, 2 * k});
}

torch::Tensor GroupNormF32Impl::forward(const torch::Tensor& x) {
  return nn::GroupNormImpl::forward(x.scalar_type() == at::kFloat ? x : x.to(at::kFloat));
}

torch::Tensor LayerNormF32Impl::forward(const torch::Tensor& x) {
  return nn::LayerNormImpl::forward(x.scalar_type() == at::kFloat ? x : x.to(at::kFloat));
}

namespace {

GroupNormF32 GroupNorm16(int channels) {
  // every BatchNorm becomes GroupNorm with channels/16 groups.
  return GroupNormF32(nn::GroupNormOptions(std::max(1, channels / 16), channels));
}

nn::Conv2d Conv(int in, int out, int kernel, int stride, int padding) {
  return nn::Conv2d(nn::Conv2dOptions(in, out, kernel).stride(stride).padding(padding).bias(false));
}

// torchvision's BasicBlock with GroupNorm.
class BasicBlockImpl : public nn::Module {
 public:
  BasicBlockImpl(int in, int out, int stride) {
    conv1_ = register_module("conv1", Conv(in, out, 3, stride, 1));
    norm1_ = register_module("norm1", GroupNorm16(out));
    conv2_ = register_module("conv2", Conv(out, out, 3, 1, 1));
    norm2_ = register_module("norm2", GroupNorm16(out));
    if (stride != 1 || in != out) {
      down_conv_ = register_module("down_conv", Conv(in, out, 1, stride, 0));
      down_norm_ = register_module("down_norm", GroupNorm16(out));
    }
  }
  torch::Tensor forward(const torch::Tensor& x) {
    auto y = torch::relu(norm1_->forward(conv1_->forward(x)));
    y = norm2_->forward(conv2_->forward(y));
    auto identity = down_conv_ ? down_norm_->forward(down_conv_->forward(x)) : x;
    return torch::relu(y + identity);
  }

 private:
  nn::Conv2d conv1_{nullptr}, conv2_{nullptr}, down_conv_{nullptr};
  GroupNormF32 norm1_{nullptr}, norm2_{nullptr}, down_norm_{nullptr};
};
TORCH_MODULE(BasicBlock);

}  // namespace

ImageEncoderImpl::ImageEncoderImpl(const EncoderConfig& config, bool feature_map_only)
    : feature_dim_(config.feature_dim) {
  nn::Sequential trunk;
  int channels = 0;
  if (config.type == "resnet18") {
    trunk->push_back(Conv(config.in_channels, 64, 7, 2, 3));
    trunk->push_back(GroupNorm16(64));
    trunk->push_back(nn::ReLU());
    trunk->push_back(nn::MaxPool2d(nn::MaxPool2dOptions(3).stride(2).padding(1)));
    int in = 64;
    for (int width : {64, 128, 256, 512}) {
      const int stride = width == 64 ? 1 : 2;
      trunk->push_back(BasicBlock(in, width, stride));
      trunk->push_back(BasicBlock(width, width, 1));
      in = width;
    }
    channels = 512;
  } else if (config.type == "small") {
    // Per level: a stride-2 3x3 conv then a stride-1 3x3 conv, each GroupNorm -> ReLU.
    int in = config.in_channels;
    for (int width : config.channels) {
      trunk->push_back(Conv(in, width, 3, 2, 1));
      trunk->push_back(GroupNorm16(width));
      trunk->push_back(nn::ReLU());
      trunk->push_back(Conv(width, width, 3, 1, 1));
      trunk->push_back(GroupNorm16(width));
      trunk->push_back(nn::ReLU());
      in = width;
    }
    channels = in;
  } else {
    throw InputError(
        Msg("config key 'encoder.type' must be 'resnet18' or 'small', got ", config.type));
  }
  trunk_ = register_module("trunk", trunk);
  trunk_channels_ = channels;
  if (feature_map_only) return;
  pool_ = register_module("pool", SpatialSoftmax(channels, config.num_keypoints));
  head_ = register_module("head", nn::Linear(2 * config.num_keypoints, config.feature_dim));
}

torch::Tensor ImageEncoderImpl::FeatureMap(torch::Tensor images) {
  if (channels_last_) images = images.contiguous(at::MemoryFormat::ChannelsLast);
  return trunk_->forward(images);
}

torch::Tensor ImageEncoderImpl::forward(torch::Tensor images) {
  MTP_CHECK(head_, "ImageEncoder built with feature_map_only has no forward()");
  return head_->forward(pool_->forward(FeatureMap(images)));
}

void ImageEncoderImpl::SetChannelsLast(bool on) {
  channels_last_ = on;
  torch::NoGradGuard no_grad;
  const auto format = on ? at::MemoryFormat::ChannelsLast : at::MemoryFormat::Contiguous;
  for (auto& p : parameters()) {
    if (p.dim() == 4) p.set_data(p.contiguous(format));
  }
}

// ---------------------------------------------------------------------------------------------
// Attention.

at::Tensor GeneratorDropout(const at::Tensor& x, double p, at::Generator* gen) {
  if (gen == nullptr || p <= 0.0) return x;
  auto keep = at::empty(x.sizes(), at::TensorOptions().dtype(x.scalar_type()))
                  .bernoulli_(1.0 - p, *gen)
                  .to(x.device());
  return x * keep * (1.0 / (1.0 - p));
}

MultiHeadAttentionImpl::MultiHeadAttentionImpl(const AttentionOptions& options)
    : options_(options) {
  const int d = options.d_model;
  q_ = register_module("q", nn::Linear(d, d));
  k_ = register_module("k", nn::Linear(d, d));
  v_ = register_module("v", nn::Linear(d, d));
  out_ = register_module("out", nn::Linear(d, d));
  if (!options.xavier_init) return;
  torch::NoGradGuard no_grad;
  for (auto* l : {&q_, &k_, &v_, &out_}) {
    nn::init::xavier_uniform_((*l)->weight);
    nn::init::zeros_((*l)->bias);
  }
}

at::Tensor MultiHeadAttentionImpl::forward(const at::Tensor& query, const at::Tensor& key,
                                           const at::Tensor& value, at::Generator* gen) {
  const int64_t b = query.size(0), lq = query.size(1), lk = key.size(1), d = query.size(2);
  const int64_t dh = d / options_.heads;
  auto split = [&](const at::Tensor& x, int64_t len) {
    return x.view({b, len, options_.heads, dh}).transpose(1, 2);  // [B, H, L, dh]
  };
  const double scale = 1.0 / std::sqrt(static_cast<double>(dh));
  auto q = split(q_->forward(query), lq);
  auto k = split(k_->forward(key), lk), v = split(v_->forward(value), lk);
  at::Tensor scores;
  if (options_.scale_queries) {
    scores = at::matmul(q * scale, k.transpose(-2, -1));
  } else {
    scores = at::matmul(q, k.transpose(-2, -1)) / std::sqrt(static_cast<double>(dh));
  }
  auto attn = at::softmax(scores, -1);
  if (options_.generator_dropout) {
    attn = GeneratorDropout(attn, options_.dropout, gen);
  } else if (options_.dropout > 0.0 && is_training()) {
    attn = at::dropout(attn, options_.dropout, true);
  }
  auto out = at::matmul(attn, v).transpose(1, 2).reshape({b, lq, d});
  return out_->forward(out);
}

int64_t CountParameters(const torch::nn::Module& module) {
  int64_t n = 0;
  for (const auto& p : module.parameters(true)) n += p.numel();
  return n;
}

}  // namespace mtp::policy
