// Pins the renderer's output bit for bit: committed datasets, trained checkpoints and result
// tables depend on the exact pixels, so a renderer change (culling, state caching, readback)
// must leave every byte of RGB, depth and segmentation as it was. Each case drives a task's
// scripted expert through a whole episode (tasks::ExpertRunner, as the dataset writer does) under
// one visual condition and hashes (64-bit FNV-1a over the raw bytes):
//   rgb:   every step's observation (the dataset frame: 128 px RGB-only render, post-processed)
//          and the RGB of the policy camera's RGB + depth + ids render every 10 steps;
//   depth: its CV_32F depth, seg: its CV_32S ids;
//   human: RGB, depth and ids of the task's human camera (512 px) at the first and a middle step.
// Two renderer-only cases (the render tests' example scene with the Panda) cover shadow maps and
// MSAA. The hashes were recorded from the renderer before any speed work (commit e1b35d2, Mesa
// 22.3.6 llvmpipe, LLVM 15). A deliberate change of what a task shows (its scene, expert or
// cameras) changes them too: MTP_RENDER_GOLDEN_PRINT=1 prints the table to paste here.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "common/error.h"
#include "sim/render/perturbation.h"
#include "sim/render/renderer.h"
#include "tasks/demos.h"
#include "tasks/env.h"
#include "tasks/registry.h"
#include "tests/sim/render/example_scene.h"
#include "tests/sim/render/shared_renderer.h"

namespace mtp::sim {
namespace {

// FNV-1a, 64 bit, over a continuous Mat's bytes, continuing from `h`.
uint64_t Fnv(const cv::Mat& m, uint64_t h) {
  EXPECT_TRUE(m.empty() || m.isContinuous());
  const auto* p = m.data;
  for (size_t i = 0, n = m.total() * m.elemSize(); i < n; ++i) {
    h ^= p[i];
    h *= 0x100000001b3ull;
  }
  return h;
}
constexpr uint64_t kFnvBasis = 0xcbf29ce484222325ull;

struct Hashes {
  uint64_t rgb = kFnvBasis, depth = kFnvBasis, seg = kFnvBasis, human = kFnvBasis;
};

struct Golden {
  const char* task;
  const char* condition;
  uint64_t seed;
  Hashes expected;
};

// The recorded hashes (see the file comment).
const std::vector<Golden> kGolden = {
    // clang-format off
    {"PushCube", "clean", 3, {0xb18acf95de6403c5ull, 0xc6fa1a8e430d70cbull, 0xa0490447a92b8e2aull, 0x98a7d07c686979dcull}},
    {"PushCube", "clean", 10007, {0x779f2e2b7d72cc79ull, 0x4e94dc6961f22676ull, 0xf6fb769dec065feaull, 0x2ed67d9fdefa9032ull}},
    {"PushCube", "red_light", 10007, {0x7dd11aa39143229dull, 0x4e94dc6961f22676ull, 0xf6fb769dec065feaull, 0x46d61b0bfbdefdecull}},
    {"PushCube", "green_light", 10007, {0x749fdc979f57394full, 0x4e94dc6961f22676ull, 0xf6fb769dec065feaull, 0xf9c7c519d096b1a4ull}},
    {"PushCube", "blue_light", 10007, {0xc8218e1e9c428eafull, 0x4e94dc6961f22676ull, 0xf6fb769dec065feaull, 0x9e131a309b67854aull}},
    {"PushCube", "saturation_jitter", 10007, {0xfb03b1e483f6ab9aull, 0x4e94dc6961f22676ull, 0xf6fb769dec065feaull, 0x2ed67d9fdefa9032ull}},
    {"PushCube", "static_distractors", 10007, {0x8d3240be405d5503ull, 0x22a4dea062db19b6ull, 0xaa940d8ffb37088aull, 0xbbbcc4c96ae968fbull}},
    {"PushCube", "no_image", 10007, {0x28bbfa5247992325ull, 0x4e94dc6961f22676ull, 0xf6fb769dec065feaull, 0x2ed67d9fdefa9032ull}},
    {"PullCube", "clean", 3, {0x46cb559e20545e4dull, 0x97f7fe8ea1d7378aull, 0x195334a867b73535ull, 0x043c10be539d1405ull}},
    {"PullCube", "clean", 10007, {0x20f16b9158180553ull, 0x49755352aa09a4c3ull, 0xb2d35dd696adf460ull, 0x666b4ee75c0bf83full}},
    {"PullCube", "red_light", 10007, {0xdca76a929dfc2766ull, 0x49755352aa09a4c3ull, 0xb2d35dd696adf460ull, 0x0eb617dd1553e1feull}},
    {"PullCube", "green_light", 10007, {0xe6f9b27453cc4dbaull, 0x49755352aa09a4c3ull, 0xb2d35dd696adf460ull, 0x50e7a7feba344a14ull}},
    {"PullCube", "blue_light", 10007, {0xaad91eee2d926683ull, 0x49755352aa09a4c3ull, 0xb2d35dd696adf460ull, 0xa63a7cbb37ba664dull}},
    {"PullCube", "saturation_jitter", 10007, {0x403fe838b80aeb7dull, 0x49755352aa09a4c3ull, 0xb2d35dd696adf460ull, 0x666b4ee75c0bf83full}},
    {"PullCube", "static_distractors", 10007, {0xa7290dda33ddc511ull, 0xcb6af327a8bc4e33ull, 0x6049a11d58c561a0ull, 0x5093a2d3068d82bbull}},
    {"PullCube", "no_image", 10007, {0x28bbfa5247992325ull, 0x49755352aa09a4c3ull, 0xb2d35dd696adf460ull, 0x666b4ee75c0bf83full}},
    {"PokeCube", "clean", 3, {0x6ebc979f96ee8f28ull, 0x1f2fef9df6553188ull, 0x02652a95f0acae92ull, 0x35bf1f16c9d35808ull}},
    {"PokeCube", "clean", 10007, {0x46a5df3d62c4ad66ull, 0x7845483b7aee9601ull, 0xa84988e727dd1c6full, 0x3fb3829058dc2b6full}},
    {"PokeCube", "red_light", 10007, {0x789283239b9e9e8aull, 0x7845483b7aee9601ull, 0xa84988e727dd1c6full, 0xedcfe5a9e85f6480ull}},
    {"PokeCube", "green_light", 10007, {0x79ccc4f1dc42e3c5ull, 0x7845483b7aee9601ull, 0xa84988e727dd1c6full, 0x9341dc8d41d980efull}},
    {"PokeCube", "blue_light", 10007, {0x4f0525d8de1d45e1ull, 0x7845483b7aee9601ull, 0xa84988e727dd1c6full, 0x120b36e9ec61218cull}},
    {"PokeCube", "saturation_jitter", 10007, {0x026f20cc35601e15ull, 0x7845483b7aee9601ull, 0xa84988e727dd1c6full, 0x3fb3829058dc2b6full}},
    {"PokeCube", "static_distractors", 10007, {0x4e1a999cbff7076full, 0xa33badef991f1c1dull, 0x19d044adee80ea0full, 0x6da715117dd2a5b3ull}},
    {"PokeCube", "no_image", 10007, {0x28bbfa5247992325ull, 0x7845483b7aee9601ull, 0xa84988e727dd1c6full, 0x3fb3829058dc2b6full}},
    {"LiftPegUpright", "clean", 3, {0x2ff8cd5cc697d5efull, 0xc7899d3c4b4504c1ull, 0xee81bbbe459f7067ull, 0x2047ff9c10cecd11ull}},
    {"LiftPegUpright", "clean", 10007, {0x4d703dfb8f283beaull, 0xcba8ac5ce3866702ull, 0x1f69bcef234b0067ull, 0xa4576617297e4e46ull}},
    {"LiftPegUpright", "red_light", 10007, {0x68605d849545ad44ull, 0xcba8ac5ce3866702ull, 0x1f69bcef234b0067ull, 0xbbf8ecda5ea1aaeeull}},
    {"LiftPegUpright", "green_light", 10007, {0x0afd8b6008defb42ull, 0xcba8ac5ce3866702ull, 0x1f69bcef234b0067ull, 0xb05e692593307c9aull}},
    {"LiftPegUpright", "blue_light", 10007, {0x86a001b16ef0e3f8ull, 0xcba8ac5ce3866702ull, 0x1f69bcef234b0067ull, 0x2fa98af0b6dcde26ull}},
    {"LiftPegUpright", "saturation_jitter", 10007, {0x6de7d6f5127ac41eull, 0xcba8ac5ce3866702ull, 0x1f69bcef234b0067ull, 0xa4576617297e4e46ull}},
    {"LiftPegUpright", "static_distractors", 10007, {0x7579c657d120d243ull, 0x2a3bf2c31bebd6f2ull, 0x9509124c43e64a87ull, 0xb32ea888163cf9eeull}},
    {"LiftPegUpright", "no_image", 10007, {0x28bbfa5247992325ull, 0xcba8ac5ce3866702ull, 0x1f69bcef234b0067ull, 0xa4576617297e4e46ull}},
    {"RollBall", "clean", 3, {0x757f0820f7bb2c20ull, 0x0c2fe7f8b6db32b5ull, 0xa0c363d69de57cdbull, 0x877685af923a2ae8ull}},
    {"RollBall", "clean", 10007, {0x006668227b2b8684ull, 0x17d23f0c9a7f9d34ull, 0x236dce7d061adbb0ull, 0x7ead688de4f64ebeull}},
    {"RollBall", "red_light", 10007, {0x6ee00a4c1cf6ce7aull, 0x17d23f0c9a7f9d34ull, 0x236dce7d061adbb0ull, 0x2d88fba8b074b65bull}},
    {"RollBall", "green_light", 10007, {0x1decaa67d13b11faull, 0x17d23f0c9a7f9d34ull, 0x236dce7d061adbb0ull, 0x9fc7a8ad9a635d39ull}},
    {"RollBall", "blue_light", 10007, {0xaa37d41a3bc94168ull, 0x17d23f0c9a7f9d34ull, 0x236dce7d061adbb0ull, 0x7deec63251a22394ull}},
    {"RollBall", "saturation_jitter", 10007, {0x5a3ce7b41f09c388ull, 0x17d23f0c9a7f9d34ull, 0x236dce7d061adbb0ull, 0x7ead688de4f64ebeull}},
    {"RollBall", "static_distractors", 10007, {0x0325a27b6f807e18ull, 0x844549c8e81440c8ull, 0x3eb02d7c2ca4a0f3ull, 0xf679872ec380b4eeull}},
    {"RollBall", "no_image", 10007, {0x47a26a84eea82325ull, 0x17d23f0c9a7f9d34ull, 0x236dce7d061adbb0ull, 0x7ead688de4f64ebeull}},
    {"example_scene_shadows", "", 0, {0x9a6e4ad116630e27ull, 0xe10fb9363e20e7a6ull, 0x4ff235c50a7e7284ull, 0xcbf29ce484222325ull}},
    {"example_scene_shadows_msaa4", "", 0, {0xa2be23b17c9f146cull, 0xe10fb9363e20e7a6ull, 0x4ff235c50a7e7284ull, 0xcbf29ce484222325ull}},
    // clang-format on
};

bool PrintTable() {
  const char* p = std::getenv("MTP_RENDER_GOLDEN_PRINT");
  return p != nullptr && *p != '\0' && std::string(p) != "0";
}

// The lights a condition renders with (only the *_light conditions change them).
Lights ConditionLights(const std::string& condition) {
  if (condition.find("_light") == std::string::npos) return {};
  return MakePerturbation(condition, 0, 0, {}, {}, {}, Camera{}).lights;
}

Hashes RunEpisode(const std::string& task, const std::string& condition, uint64_t seed) {
  tasks::EnvConfig cfg;
  cfg.task = task;
  cfg.condition = condition;
  // The world the hashes were recorded in (the simple fingers): the pin is about the renderer,
  // and the experts' motions differ between grips.
  cfg.world = sim::StoredWorldDefaults();
  Renderer& r = SharedRenderer();
  tasks::Env env(cfg, &r);
  tasks::ExpertRunner expert(env, seed);
  const Lights lights = ConditionLights(condition);
  const Camera human = env.task().human_camera();
  const int mid = env.max_episode_steps() / 2;
  Hashes h;
  RenderOutput out;
  ScenePoses poses;
  cv::Mat obs = expert.reset_observation().rgb;
  for (int step = 0;; ++step) {
    h.rgb = Fnv(obs, h.rgb);
    if (step % 10 == 0) {
      env.RenderPolicyCamera({true, true, true}, &out, &poses);
      EXPECT_EQ(cv::norm(out.rgb, obs, cv::NORM_INF), 0)
          << task << " " << condition << " step " << step << ": RGB-only and RGB + aux differ";
      h.rgb = Fnv(out.rgb, h.rgb);
      h.depth = Fnv(out.depth, h.depth);
      h.seg = Fnv(out.segmentation, h.seg);
    }
    if (step == 0 || step == mid) {
      env.RenderPolicyCamera({false, false, false}, &out, &poses);  // the poses drawn
      r.Render(poses, human, lights, {true, true, true}, &out);
      h.human = Fnv(out.segmentation, Fnv(out.depth, Fnv(out.rgb, h.human)));
    }
    if (expert.done()) break;
    obs = expert.Step().obs.rgb;
  }
  return h;
}

// The example scene with the Panda, seen whole from the side (256 px) and cut by the policy
// camera's frustum (128 px), with shadow maps, and optionally MSAA (its own renderer).
Hashes RunExampleScene(bool msaa) {
  static std::unique_ptr<Renderer> ms;
  RendererConfig rc;
  rc.msaa_samples = 4;
  if (msaa && !ms) ms = Renderer::Create(rc);
  Renderer& r = msaa ? *ms : SharedRenderer();
  const ExampleScene ex = MakeExampleScene({0.05, 0.02}, {0.2, -0.05}, true);
  r.SetScene(ex.scene);
  Lights lights;
  lights.shadows = true;
  Hashes h;
  RenderOutput out;
  Camera side;  // sees the whole robot
  side.eye = Eigen::Vector3d(0.7, 0.6, 0.7);
  side.target = Eigen::Vector3d(0, 0, 0.25);
  side.width = side.height = 256;
  for (const Camera& cam : {side, Camera{}}) {  // Camera{}: PushCube's policy camera, 128 px
    r.Render(ex.poses, cam, lights, {true, true, true}, &out);
    h.rgb = Fnv(out.rgb, h.rgb);
    h.depth = Fnv(out.depth, h.depth);
    h.seg = Fnv(out.segmentation, h.seg);
  }
  return h;
}

TEST(RenderGolden, EveryTaskAndConditionRendersTheRecordedBytes) {
  std::vector<Golden> got;
  const std::vector<std::string> task_names = tasks::TaskNames();
  const std::vector<std::string> conditions = tasks::ConditionNames();
  for (const std::string& task : task_names) {
    got.push_back({task.c_str(), "clean", 3, {}});
    for (const std::string& c : conditions) got.push_back({task.c_str(), c.c_str(), 10007, {}});
  }
  got.push_back({"example_scene_shadows", "", 0, {}});
  got.push_back({"example_scene_shadows_msaa4", "", 0, {}});
  for (Golden& g : got) {
    const std::string task = g.task;
    if (task == "example_scene_shadows")
      g.expected = RunExampleScene(false);
    else if (task == "example_scene_shadows_msaa4")
      g.expected = RunExampleScene(true);
    else
      g.expected = RunEpisode(task, g.condition, g.seed);
  }
  if (PrintTable()) {
    for (const Golden& g : got)
      std::printf(
          "{\"%s\", \"%s\", %llu, {0x%016llxull, 0x%016llxull, 0x%016llxull, 0x%016llxull}},\n",
          g.task, g.condition, static_cast<unsigned long long>(g.seed),
          static_cast<unsigned long long>(g.expected.rgb),
          static_cast<unsigned long long>(g.expected.depth),
          static_cast<unsigned long long>(g.expected.seg),
          static_cast<unsigned long long>(g.expected.human));
  }
  ASSERT_EQ(got.size(), kGolden.size()) << "cases differ from the recorded table";
  for (size_t i = 0; i < got.size(); ++i) {
    const Golden& g = got[i];
    const Golden& e = kGolden[i];
    ASSERT_EQ(std::string(g.task), e.task);
    ASSERT_EQ(std::string(g.condition), e.condition);
    ASSERT_EQ(g.seed, e.seed);
    const std::string what = Msg(g.task, " ", g.condition, " seed ", g.seed, ": ");
    EXPECT_EQ(g.expected.rgb, e.expected.rgb) << what << "RGB differs";
    EXPECT_EQ(g.expected.depth, e.expected.depth) << what << "depth differs";
    EXPECT_EQ(g.expected.seg, e.expected.seg) << what << "segmentation differs";
    EXPECT_EQ(g.expected.human, e.expected.human) << what << "human camera differs";
  }
}

}  // namespace
}  // namespace mtp::sim
