// Rendering microbenchmarks: one policy-camera RGB render with
// readback, the same with depth + segmentation, and a physics control step followed by a render
// (what one environment step costs). The scene is the World's PushCube-like scene: table, ground,
// the Panda's link meshes, a cube of half-size 2 cm and the goal target.
#include <benchmark/benchmark.h>

#include <Eigen/Core>

#include "sim/render/renderer.h"
#include "sim/world.h"

namespace {

using mtp::sim::Camera;
using mtp::sim::Lights;
using mtp::sim::RenderOutput;
using mtp::sim::RenderRequest;

mtp::sim::Renderer& SharedRenderer() {
  static std::unique_ptr<mtp::sim::Renderer> r = mtp::sim::Renderer::Create();
  return *r;
}

// A World with the tasks' table and the robot in its rest pose, plus a cube and a goal marker.
std::unique_ptr<mtp::sim::World> MakeWorld() {
  auto world = std::make_unique<mtp::sim::World>();
  mtp::sim::ActorSpec cube;
  cube.name = "cube";
  cube.shape.type = mtp::sim::ShapeType::kBox;
  cube.shape.size = Eigen::Vector3d::Constant(0.02);
  cube.color = {12.f / 255, 42.f / 255, 160.f / 255, 1};
  cube.pose.p = Eigen::Vector3d(0.02, 0.03, 0.02);
  world->AddActor(cube);
  mtp::sim::ActorSpec goal;
  goal.name = "goal";
  goal.type = mtp::sim::BodyType::kVisualOnly;
  goal.shape.type = mtp::sim::ShapeType::kTarget;
  goal.shape.size = Eigen::Vector3d(0.1, 0, 0);
  goal.pose.p = Eigen::Vector3d(0.22, 0.03, 0.001);
  world->AddActor(goal);
  const Eigen::VectorXd rest = mtp::sim::RestQpos();
  world->robot().SetQpos(rest);
  world->robot().SetDriveTargets(rest);
  return world;
}

// Args: image size (px), outputs (0 = RGB only, 1 = RGB + depth + segmentation).
void BM_Render(benchmark::State& state) {
  auto world = MakeWorld();
  mtp::sim::Renderer& r = SharedRenderer();
  r.SetScene(world->scene());
  mtp::sim::ScenePoses poses;
  world->ScenePosesInto(&poses);
  Camera cam;  // PushCube's policy camera
  cam.width = cam.height = static_cast<int>(state.range(0));
  RenderRequest req;
  req.depth = req.segmentation = state.range(1) == 1;
  RenderOutput out;
  r.Render(poses, cam, Lights{}, req, &out);  // warm-up: framebuffer allocation, shader JIT
  for (auto _ : state) {
    r.Render(poses, cam, Lights{}, req, &out);
    benchmark::DoNotOptimize(out.rgb.data);
  }
  state.counters["renders_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.SetLabel(r.device_description());
}
BENCHMARK(BM_Render)
    ->ArgsProduct({{128, 512}, {0, 1}})
    ->ArgNames({"px", "aux"})
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();

// The fixed cost of a frame (clears, synchronisation, readback) and the cost per draw call:
// N tiny boxes (1 cm, a few pixels each), 128 x 128 RGB. Arg: N.
void BM_RenderFixedCost(benchmark::State& state) {
  mtp::sim::SceneDescription scene;
  const int n = static_cast<int>(state.range(0));
  scene.bodies.resize(n);
  for (int i = 0; i < n; ++i) {
    scene.bodies[i].name = "box" + std::to_string(i);
    scene.bodies[i].segmentation_id = i + 1;
    scene.bodies[i].geoms.resize(1);
    scene.bodies[i].geoms[0].shape.size = Eigen::Vector3d::Constant(0.005);
  }
  mtp::sim::ScenePoses poses(n);
  for (int i = 0; i < n; ++i)
    poses[i].p = Eigen::Vector3d(-0.1 + 0.01 * (i % 8), 0.02 * (i / 8), 0.1);
  mtp::sim::Renderer& r = SharedRenderer();
  r.SetScene(scene);
  RenderOutput out;
  const Camera cam;
  r.Render(poses, cam, Lights{}, RenderRequest{}, &out);
  for (auto _ : state) {
    r.Render(poses, cam, Lights{}, RenderRequest{}, &out);
    benchmark::DoNotOptimize(out.rgb.data);
  }
  state.counters["renders_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RenderFixedCost)
    ->Arg(1)
    ->Arg(16)
    ->ArgName("draws")
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();

// Args: 0 = control step only (5 physics substeps), 1 = control step + 128 x 128 RGB render.
void BM_ControlStepRender(benchmark::State& state) {
  auto world = MakeWorld();
  mtp::sim::Renderer& r = SharedRenderer();
  const bool render = state.range(0) == 1;
  if (render) r.SetScene(world->scene());
  const mtp::sim::WorldState start = world->GetState();
  mtp::sim::ScenePoses poses;
  RenderOutput out;
  const Camera cam;
  int steps = 0;
  for (auto _ : state) {
    world->StepControl();
    if (render) {
      world->ScenePosesInto(&poses);
      r.Render(poses, cam, Lights{}, RenderRequest{}, &out);
      benchmark::DoNotOptimize(out.rgb.data);
    }
    if (++steps == 50) {  // one episode's length, then back to the start state
      state.PauseTiming();
      world->SetState(start);
      steps = 0;
      state.ResumeTiming();
    }
  }
  state.counters["steps_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ControlStepRender)
    ->Arg(0)
    ->Arg(1)
    ->ArgName("render")
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
