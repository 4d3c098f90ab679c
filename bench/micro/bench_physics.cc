// Physics microbenchmarks on the "default" scene (sim/default_scene.h): the Panda and one cube of
// edge 4 cm on the table.
//   BM_PhysicsSubstep   one 100 Hz physics step (drives, contacts, canonical ordering)
//   BM_ControlStep      one 20 Hz control step: pd_ee_delta_pos action (KDL IK) + 5 substeps
//   BM_ControlStepJoint the same with pd_joint_delta_pos (no IK)
//   BM_ControlStepSimpleFingers BM_ControlStep with the simple fingers (one box per finger, no
//                       torsion: configs/world/simple_fingers.yaml), the default world's price
//   BM_Reset            an episode reset: robot qpos + cube pose (teleports, contact cache drop)
//   BM_SetState         exact restore of a saved WorldState
// Target: >= 3000 control steps per second on one core (docs/physics.md).
//   build/release/bench/bench_physics --benchmark_format=json
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "sim/controller.h"
#include "sim/default_scene.h"
#include "sim/world.h"

namespace {

using namespace mtp::sim;

std::unique_ptr<World> MakeScene(const WorldConfig& config = WorldConfig{}) {
  auto world = std::make_unique<World>(config);
  BuildScene("default", 0, world.get());
  for (int i = 0; i < 20; ++i) world->StepPhysics();  // warm-up: cube settled, contacts present
  return world;
}

void BM_PhysicsSubstep(benchmark::State& state) {
  auto world = MakeScene();
  for (auto _ : state) world->StepPhysics();
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PhysicsSubstep);

// Random actions pushing down towards the cube, so contacts are exercised.
void ControlLoop(benchmark::State& state, const std::string& mode,
                 const WorldConfig& config = WorldConfig{}) {
  auto world = MakeScene(config);
  auto ctrl = MakeController(mode);
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Eigen::VectorXd> actions(256, Eigen::VectorXd(ctrl->action_dim()));
  for (auto& a : actions)
    for (int i = 0; i < a.size(); ++i) a[i] = 0.3 * u(rng);
  const WorldState start = world->GetState();
  size_t k = 0;
  for (auto _ : state) {
    ctrl->SetAction(actions[k++ % actions.size()], world->robot());
    world->StepControl();
    if (k % 256 == 0) {  // stay near the cube
      state.PauseTiming();
      world->SetState(start);
      state.ResumeTiming();
    }
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["control_steps_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

void BM_ControlStep(benchmark::State& state) { ControlLoop(state, "pd_ee_delta_pos"); }
BENCHMARK(BM_ControlStep);
void BM_ControlStepJoint(benchmark::State& state) { ControlLoop(state, "pd_joint_delta_pos"); }
BENCHMARK(BM_ControlStepJoint);
void BM_ControlStepSimpleFingers(benchmark::State& state) {
  ControlLoop(state, "pd_ee_delta_pos", StoredWorldDefaults());
}
BENCHMARK(BM_ControlStepSimpleFingers);

void BM_Reset(benchmark::State& state) {
  auto world = MakeScene();
  std::mt19937_64 rng(2);
  std::normal_distribution<double> noise(0, 0.02);
  for (auto _ : state) {
    Eigen::VectorXd q = RestQpos();
    for (int i = 0; i < 7; ++i) q[i] += noise(rng);
    world->robot().SetQpos(q);
    world->SetActorPose(0, Pose{Eigen::Vector3d(noise(rng), noise(rng), kDefaultCubeHalfSize),
                                Eigen::Quaterniond::Identity()});
    benchmark::DoNotOptimize(world->GetState());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Reset);

void BM_SetState(benchmark::State& state) {
  auto world = MakeScene();
  const WorldState s = world->GetState();
  for (auto _ : state) world->SetState(s);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SetState);

}  // namespace

BENCHMARK_MAIN();
