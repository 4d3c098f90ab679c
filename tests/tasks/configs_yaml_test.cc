// Every config struct of sim/ and tasks/ goes through the one field table: its expanded YAML
// reads back to the same values, and a misspelt key is rejected naming its path.
#include <gtest/gtest.h>

#include "common/config_fields.h"
#include "sim/render/perturbation.h"
#include "sim/render/renderer.h"
#include "sim/world.h"
#include "tasks/demos.h"
#include "tasks/env.h"

namespace mtp {
namespace {

template <typename C>
void ExpectRoundTrip(const C& config) {
  const std::string text = ToYamlText(config);
  const C back = FromYamlText<C>(text, "test");
  EXPECT_EQ(FlattenConfig(back), FlattenConfig(config)) << text;
  EXPECT_EQ(ToYamlText(back), text);
}

TEST(ConfigsYamlTest, EnvConfigWithItsWorldRoundTrips) {
  tasks::EnvConfig c;
  c.task = "RollBall";
  c.condition = "green_light";
  c.world.solver_iterations = 37;
  c.world.contact_margin = 0.0015;
  c.world.robot_self_collision = true;
  ExpectRoundTrip(c);
  tasks::EnvConfig read;
  ApplyYaml(YAML::Load("task: PokeCube\nworld: {solver_iterations: 12}"), &read);
  EXPECT_EQ(read.task, "PokeCube");
  EXPECT_EQ(read.world.solver_iterations, 12);
  EXPECT_EQ(read.world.sim_freq, sim::WorldConfig().sim_freq);
  try {
    ApplyYaml(YAML::Load("world: {solver_iteration: 12}"), &read);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'world.solver_iteration'"), std::string::npos)
        << e.what();
  }
}

TEST(ConfigsYamlTest, DemoPerturbationAndCameraConfigsRoundTrip) {
  tasks::DemoConfig d;
  d.task = "LiftPegUpright";
  d.episodes = 7;
  d.seed_start = 123;
  d.out_dir = "demos/x";
  ExpectRoundTrip(d);
  sim::PerturbationConfig p;
  p.num_distractors = 5;
  p.table_lo = {-0.5, -1.0};
  ExpectRoundTrip(p);
  sim::Camera cam;
  cam.eye = {0.25, -0.125, 0.5};
  cam.fovy = 1.2;
  ExpectRoundTrip(cam);
  sim::Camera read;
  ApplyYaml(YAML::Load("eye: [1, 2, 3]"), &read);
  EXPECT_EQ(read.eye, Eigen::Vector3d(1, 2, 3));
  EXPECT_THROW(ApplyYaml(YAML::Load("eye: [1, 2]"), &read), InputError);
  EXPECT_NO_THROW(read.Validate());
  ApplyYaml(YAML::Load("target: [1, 2, 3]"), &read);
  EXPECT_THROW(read.Validate(), InputError) << "eye and target coincide";
}

}  // namespace
}  // namespace mtp
