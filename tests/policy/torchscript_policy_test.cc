// TorchScript policies: a module written here with torch::jit (as torch.jit.save writes one)
// and its spec. The module echoes its inputs into its actions, so each test reads back exactly
// what forward() received: the images in [0, 1], the (normalised) state window, the episode's
// noise, and which of its rows the policy executes.
#include <gtest/gtest.h>
#include <torch/script.h>
#include <torch/torch.h>

#include <fstream>
#include <functional>

#include "common/error.h"
#include "policy/checkpoint.h"
#include "policy/registry.h"
#include "policy/torchscript/torchscript_policy.h"
#include "tests/policy/synthetic.h"

namespace mtp::policy {
namespace {

using synthetic::TempDirTest;
using TorchScriptTest = TempDirTest;

constexpr int kState = 5, kAction = 4, kHorizon = 6;

// forward(rgb, state, noise) -> [B, 6, 4]: action k = (mean of the frames, the last state's
// value 0, noise[k, 2], k).
const char* kEchoSource = R"(
def forward(self, rgb, state, noise):
    b = state.size(0)
    k = torch.arange(6.0).unsqueeze(0).expand(b, 6)
    mean = rgb.mean(dim=[1, 2, 3, 4]).unsqueeze(1).expand(b, 6)
    s0 = state[:, -1, 0].unsqueeze(1).expand(b, 6)
    return torch.stack([mean, s0, noise[:, :, 2], k], dim=2)
)";

std::string WriteFile(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
  return path;
}

class Echo {
 public:
  explicit Echo(const TempDirTest& dir, const std::string& source = kEchoSource,
                const std::string& extra_spec = "") {
    torch::jit::Module m("Echo");
    m.define(source);
    m.save(dir.Path("echo.pt"));
    spec = WriteFile(dir.Path("echo.yaml"),
                     "torchscript: echo.pt\ntask: PushCube\ninputs: [rgb, state, noise]\n"
                     "n_obs_steps: 2\nimage_size: 32\ncrop_size: 16\naction_horizon: 6\n"
                     "act_horizon: 3\nstate_dim: 5\naction_dim: 4\n" +
                         extra_spec);
  }
  std::string spec;
};

Observation Frame(int value, float s0) {
  Observation o;
  o.rgb = torch::full({64, 64, 3}, value, torch::kUInt8);
  o.state = torch::zeros({kState});
  o.state[0] = s0;
  return o;
}

TEST_F(TorchScriptTest, ASpecReadsAsACheckpointOfAnUntrainableRegisteredKind) {
  Echo echo(*this);
  const CheckpointMeta meta = ReadCheckpointMeta(echo.spec);
  EXPECT_EQ(meta.config.policy, kTorchScriptPolicy);
  EXPECT_EQ(meta.config.task, "PushCube");
  EXPECT_EQ(meta.config.obs.n_obs_steps, 2);
  EXPECT_EQ(meta.config.obs.pred_horizon, 1 + kHorizon);
  EXPECT_EQ(meta.config.obs.CropSize(), 16);
  EXPECT_FALSE(FindPolicy(kTorchScriptPolicy).family->trainable);
  EXPECT_THROW(MakePolicy(meta.config, at::kCPU), InputError);
  auto policy = LoadPolicy(echo.spec, at::kCPU);
  Batch batch;
  at::Generator gen = MakeGenerator(1);
  EXPECT_THROW(policy->ComputeLoss(batch, gen), InputError);
}

TEST_F(TorchScriptTest, ForwardGetsImagesInUnitRangeRawStateAndTheEpisodesNoise) {
  Echo echo(*this);
  auto policy = LoadPolicy(echo.spec, at::kCPU);
  ObsWindow w;
  w.rgb = torch::full({2, 2, 3, 64, 64}, 255, torch::kUInt8);
  w.rgb[1].fill_(51);  // 0.2
  w.state = torch::zeros({2, 2, kState});
  w.state.select(2, 0).copy_(torch::tensor({{9.0f, 0.25f}, {9.0f, -3.0f}}));
  Generators gens = {MakeGenerator(7), MakeGenerator(8)};
  const at::Tensor chunk = policy->PredictChunk(w, gens);
  ASSERT_EQ(chunk.sizes(), (std::vector<int64_t>{2, 1 + kHorizon, kAction}));
  // Row 0 stands before the current step (never executed): zero.
  EXPECT_EQ(chunk.select(1, 0).abs().max().item<float>(), 0.0f);
  const at::Tensor a = chunk.slice(1, 1);
  EXPECT_NEAR(a[0][0][0].item<float>(), 1.0, 1e-6);
  EXPECT_NEAR(a[1][0][0].item<float>(), 0.2, 1e-6);
  EXPECT_FLOAT_EQ(a[0][0][1].item<float>(), 0.25f);  // the current step's state, raw
  EXPECT_FLOAT_EQ(a[1][0][1].item<float>(), -3.0f);
  for (int k = 0; k < kHorizon; ++k) EXPECT_FLOAT_EQ(a[0][k][3].item<float>(), k);
  // The noise of episode b is that of its own generator, as a batch of one draws it.
  at::Generator g8 = MakeGenerator(8);
  const at::Tensor noise8 = NoiseLike(torch::empty({1, kHorizon, kAction}), g8);
  EXPECT_TRUE(torch::equal(a[1].select(1, 2), noise8[0].select(1, 2)));
  EXPECT_FALSE(torch::equal(a[0].select(1, 2), a[1].select(1, 2)));
}

TEST_F(TorchScriptTest, NormalisationScalesTheStateInAndTheActionsOut) {
  Echo echo(*this, kEchoSource,
            "normalization:\n  state_min: [0, 0, 0, 0, 0]\n  state_max: [4, 1, 1, 1, 1]\n"
            "  action_min: [0, 0, 0, 0]\n  action_max: [2, 2, 2, 20]\n");
  auto policy = LoadPolicy(echo.spec, at::kCPU);
  ObsWindow w;
  w.rgb = torch::zeros({1, 2, 3, 64, 64}, torch::kUInt8);  // mean 0 -> action 0 = (0 + 1)
  w.state = torch::zeros({1, 2, kState});
  w.state[0][1][0] = 3.0f;  // (3 - 2) * 2 / 4 = 0.5 in, (0.5 + 1) out
  Generators gens = {MakeGenerator(1)};
  const at::Tensor a = policy->PredictChunk(w, gens).slice(1, 1);
  EXPECT_NEAR(a[0][0][0].item<float>(), 1.0, 1e-6);
  EXPECT_NEAR(a[0][0][1].item<float>(), 1.5, 1e-6);
  EXPECT_NEAR(a[0][4][3].item<float>(), 4.0 * 10.0 + 10.0, 1e-4);  // 4 -> 4 / (2 / 20) + 10
}

TEST_F(TorchScriptTest, SelectActionsExecutesTheRowsFromTheCurrentStep) {
  Echo echo(*this);
  auto policy = LoadPolicy(echo.spec, at::kCPU);
  policy->Reset(1);
  at::Generator gen = MakeGenerator(3);
  // act_horizon 3: rows 0, 1, 2 of a chunk, then a new chunk from the window of step 3.
  std::vector<float> k, s0;
  for (int t = 0; t < 6; ++t) {
    const at::Tensor a = policy->SelectAction(Frame(0, static_cast<float>(t)), gen);
    ASSERT_EQ(a.sizes(), (std::vector<int64_t>{kAction}));
    k.push_back(a[3].item<float>());
    s0.push_back(a[1].item<float>());
  }
  EXPECT_EQ(k, (std::vector<float>{0, 1, 2, 0, 1, 2}));
  EXPECT_EQ(s0, (std::vector<float>{0, 0, 0, 3, 3, 3}));  // the state of the predicting step
  EXPECT_EQ(policy->chunks_predicted(), 2);
}

TEST_F(TorchScriptTest, BadSpecsAndModulesAreInputErrorsNamingTheFileAndTheProblem) {
  const auto expect_error = [](const std::function<void()>& f, const std::string& part) {
    try {
      f();
      ADD_FAILURE() << "no error, wanted: " << part;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  Echo echo(*this);
  const auto spec = [&](const std::string& text) { return WriteFile(Path("bad.yaml"), text); };
  const std::string base = "torchscript: echo.pt\nstate_dim: 5\naction_dim: 4\n";
  expect_error([&] { ReadTorchScriptSpec(spec(base + "horizon: 3\n")); }, "horizon");
  expect_error([&] { ReadTorchScriptSpec(spec(base + "inputs: [rgb, depth]\n")); },
               "inputs[1]: unknown input 'depth'");
  expect_error([&] { ReadTorchScriptSpec(spec(base + "act_horizon: 20\n")); }, "act_horizon");
  expect_error([&] { ReadTorchScriptSpec(spec("torchscript: echo.pt\naction_dim: 4\n")); },
               "state_dim");
  expect_error(
      [&] {
        ReadTorchScriptSpec(spec(base + "normalization: {state_min: [0], state_max: [1]}\n"));
      },
      "must hold 5 numbers");
  expect_error([&] { ReadTorchScriptSpec(Path("none.yaml")); }, "does not exist");
  expect_error(
      [&] { LoadPolicy(spec("torchscript: gone.pt\nstate_dim: 5\naction_dim: 4\n"), at::kCPU); },
      "gone.pt' does not exist");
  WriteFile(Path("junk.pt"), "not a zip archive");
  expect_error(
      [&] { LoadPolicy(spec("torchscript: junk.pt\nstate_dim: 5\naction_dim: 4\n"), at::kCPU); },
      "is not a TorchScript module");

  ObsWindow w;
  w.rgb = torch::zeros({1, 2, 3, 64, 64}, torch::kUInt8);
  w.state = torch::zeros({1, 2, kState});
  Generators gens = {MakeGenerator(1)};
  // Two inputs for a three-argument forward(): the call fails, naming the module.
  auto two = LoadPolicy(WriteFile(Path("two.yaml"), base + "n_obs_steps: 2\naction_horizon: 6\n"
                                                           "act_horizon: 3\n"),
                        at::kCPU);
  expect_error([&] { two->PredictChunk(w, gens); }, "forward() failed on inputs [rgb, state]");
  {
    Echo wrong(*this, "def forward(self, rgb, state, noise):\n    return noise[:, :3]\n");
    auto p = LoadPolicy(wrong.spec, at::kCPU);
    expect_error([&] { p->PredictChunk(w, gens); }, "returned shape [1, 3, 4], expected [1, 6, 4]");
  }
  {
    Echo nan(*this, "def forward(self, rgb, state, noise):\n    return noise * float('nan')\n");
    auto p = LoadPolicy(nan.spec, at::kCPU);
    expect_error([&] { p->PredictChunk(w, gens); }, "non-finite actions");
  }
  {
    Echo tuple(*this, "def forward(self, rgb, state, noise):\n    return (noise, noise)\n");
    auto p = LoadPolicy(tuple.spec, at::kCPU);
    expect_error([&] { p->PredictChunk(w, gens); }, "expected a tensor");
  }
}

}  // namespace
}  // namespace mtp::policy
