// Shapes and parameter counts of every module for every preset. Counts are checked against a
// hand formula written here from the layer list (independently of the module code), and the
// ResNet18 trunk against torchvision's published count.
#include <ATen/ATen.h>
#include <gtest/gtest.h>

#include <cmath>

#include "common/config_fields.h"
#include "policy/config.h"
#include "policy/networks.h"
#include "policy/samplers.h"
#include "policy/unet/unet_net.h"

namespace mtp::policy {
namespace {

int64_t Conv2d(int64_t in, int64_t out, int64_t k, bool bias) {
  return in * out * k * k + (bias ? out : 0);
}
int64_t Conv1d(int64_t in, int64_t out, int64_t k) { return in * out * k + out; }
int64_t Norm(int64_t c) { return 2 * c; }
int64_t Linear(int64_t in, int64_t out) { return in * out + out; }

int64_t ResNet18Trunk(int in_ch) {
  auto block = [](int in, int out, int stride) {
    int64_t n = Conv2d(in, out, 3, false) + Norm(out) + Conv2d(out, out, 3, false) + Norm(out);
    if (stride != 1 || in != out) n += Conv2d(in, out, 1, false) + Norm(out);
    return n;
  };
  int64_t n = Conv2d(in_ch, 64, 7, false) + Norm(64);
  int in = 64;
  for (int w : {64, 128, 256, 512}) {
    n += block(in, w, w == 64 ? 1 : 2) + block(w, w, 1);
    in = w;
  }
  return n;
}

int64_t EncoderParams(const EncoderConfig& e) {
  int64_t n = 0;
  int last = 0;
  if (e.type == "resnet18") {
    n = ResNet18Trunk(e.in_channels);
    last = 512;
  } else {
    int in = e.in_channels;
    for (int w : e.channels) {
      n += Conv2d(in, w, 3, false) + Norm(w) + Conv2d(w, w, 3, false) + Norm(w);
      in = w;
    }
    last = in;
  }
  return n + Conv2d(last, e.num_keypoints, 1, true) + Linear(2 * e.num_keypoints, e.feature_dim);
}

int64_t UnetParams(int a, int g, const UnetConfig& u) {
  const int d = u.time_embed_dim, k = u.kernel_size, cond = d + g;
  auto res = [&](int in, int out) {
    return Conv1d(in, out, k) + Norm(out) + Conv1d(out, out, k) + Norm(out) +
           Linear(cond, 2 * out) + (in != out ? Conv1d(in, out, 1) : 0);
  };
  int64_t n = Linear(d, 4 * d) + Linear(4 * d, d);
  std::vector<int> dims = {a};
  dims.insert(dims.end(), u.down_dims.begin(), u.down_dims.end());
  const int levels = static_cast<int>(u.down_dims.size());
  for (int i = 0; i < levels; ++i) {
    n += res(dims[i], dims[i + 1]) + res(dims[i + 1], dims[i + 1]);
    if (i + 1 < levels) n += Conv1d(dims[i + 1], dims[i + 1], 3);
  }
  n += 2 * res(dims.back(), dims.back());
  for (int i = levels - 1; i >= 1; --i) {
    n += res(2 * dims[i + 1], dims[i]) + res(dims[i], dims[i]) +
         Conv1d(dims[i], dims[i], 4);  // ConvTranspose1d has the same count
  }
  const int s = u.down_dims.front();
  return n + Conv1d(s, s, k) + Norm(s) + Conv1d(s, a, 1);
}

PolicyConfig Preset(const std::string& name) {
  PolicyConfig c;
  ApplyYamlFile(PresetPath(name), &c);
  c.action_dim = 7;
  c.state_dim = 28;
  return c;
}

TEST(NetworksTest, ResNet18TrunkMatchesTorchvision) {
  // torchvision resnet18: 11,689,512 parameters, of which the fc layer is 512 * 1000 + 1000.
  EXPECT_EQ(ResNet18Trunk(3), 11689512 - 513000);
  EncoderConfig e;
  e.type = "resnet18";
  ImageEncoder enc(e);
  EXPECT_EQ(CountParameters(*enc), 11689512 - 513000 + 512 * 32 + 32 + 64 * 64 + 64);
}

TEST(NetworksTest, EncoderShapesAndCountsForEveryPresetAndChannelCount) {
  for (const std::string preset : {"quick", "cpu", "paper"}) {
    for (int channels : {3, 2}) {
      SCOPED_TRACE(preset + " channels " + std::to_string(channels));
      auto c = Preset(preset);
      c.encoder.in_channels = channels;
      ImageEncoder enc(c.encoder);
      EXPECT_EQ(CountParameters(*enc), EncoderParams(c.encoder));
      const int crop = c.obs.CropSize();
      auto x = at::rand({2, channels, crop, crop}) * 2 - 1;
      auto y = enc->forward(x);
      EXPECT_EQ(y.sizes(), at::IntArrayRef({2, c.encoder.feature_dim}));
      EXPECT_TRUE(at::isfinite(y).all().item<bool>());
    }
  }
}

TEST(NetworksTest, SpatialSoftmaxFindsTheBrightSpot) {
  SpatialSoftmax pool(1, 1);
  {
    at::NoGradGuard g;
    for (auto& p : pool->parameters()) p.zero_();
    pool->parameters()[0].fill_(1.0);  // 1x1 conv weight: the map is the input
  }
  auto img = at::zeros({1, 1, 9, 9});
  img[0][0][2][6] = 50.0;  // row 2 (y = -0.5), column 6 (x = 0.5)
  auto kp = pool->forward(img);
  EXPECT_NEAR(kp[0][0].item<double>(), 0.5, 1e-4);
  EXPECT_NEAR(kp[0][1].item<double>(), -0.5, 1e-4);
}

TEST(NetworksTest, UnetShapesAndCountsForEveryPreset) {
  for (const std::string preset : {"quick", "cpu", "paper"}) {
    SCOPED_TRACE(preset);
    auto c = Preset(preset);
    const int g = c.obs.n_obs_steps * (c.encoder.feature_dim + c.state_dim);
    ConditionalUnet1D unet(c.action_dim, g, c.unet);
    EXPECT_EQ(CountParameters(*unet), UnetParams(c.action_dim, g, c.unet));
    auto x = at::randn({3, c.obs.pred_horizon, c.action_dim});
    auto y = unet->forward(x, at::tensor({0.0f, 50.0f, 99.0f}), at::randn({3, g}));
    EXPECT_EQ(y.sizes(), x.sizes());
    ObsUnetNet net(c);
    EXPECT_EQ(CountParameters(*net),
              EncoderParams(c.encoder) + UnetParams(c.action_dim, g, c.unet));
    const int crop = c.obs.CropSize();
    auto feat = net->EncodeObs(at::rand({3, c.obs.n_obs_steps, 3, crop, crop}),
                               at::randn({3, c.obs.n_obs_steps, c.state_dim}));
    EXPECT_EQ(feat.sizes(), at::IntArrayRef({3, g}));
  }
}

TEST(NetworksTest, UnetConditionChangesTheOutput) {
  auto c = Preset("quick");
  ConditionalUnet1D unet(4, 10, c.unet);
  auto x = at::randn({1, 16, 4});
  auto a = unet->forward(x, at::tensor({5.0f}), at::zeros({1, 10}));
  auto b = unet->forward(x, at::tensor({5.0f}), at::ones({1, 10}));
  auto t = unet->forward(x, at::tensor({60.0f}), at::zeros({1, 10}));
  EXPECT_GT((a - b).abs().max().item<double>(), 1e-4);
  EXPECT_GT((a - t).abs().max().item<double>(), 1e-4);
}

TEST(NetworksTest, SinusoidalEmbeddingClosedForm) {
  auto e = SinusoidalEmbedding(at::tensor({0.0f, 3.0f}), 8);
  ASSERT_EQ(e.sizes(), at::IntArrayRef({2, 8}));
  for (int i = 0; i < 4; ++i) {
    const double w = std::exp(-std::log(10000.0) * i / 3.0);
    EXPECT_NEAR(e[0][i].item<double>(), 0.0, 1e-6);
    EXPECT_NEAR(e[0][4 + i].item<double>(), 1.0, 1e-6);
    EXPECT_NEAR(e[1][i].item<double>(), std::sin(3.0 * w), 1e-5);
    EXPECT_NEAR(e[1][4 + i].item<double>(), std::cos(3.0 * w), 1e-5);
  }
}

TEST(NetworksTest, ChannelsLastGivesTheSameFeatures) {
  auto c = Preset("cpu");
  ImageEncoder enc(c.encoder);
  auto x = at::rand({2, 3, 58, 58});
  auto a = enc->forward(x);
  enc->SetChannelsLast(true);
  auto b = enc->forward(x);
  EXPECT_LT((a - b).abs().max().item<double>(), 1e-4);
}

}  // namespace
}  // namespace mtp::policy
