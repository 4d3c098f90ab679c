// `mtpbench demos`: scripted-expert demonstration datasets.
//   mtpbench demos --task PushCube --episodes 50 --out demos/PushCube [--seed-start 0] [--force]
//   mtpbench demos --task RollBall --measure 200      # expert success rate, nothing written
//   mtpbench demos --task LiftPegUpright --measure 200 --world configs/world/maniskill_grip.yaml
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

#include "bench/cli/commands.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "common/progress.h"
#include "sim/render/renderer.h"
#include "tasks/demos.h"
#include "tasks/registry.h"

namespace mtp::cli {

namespace {

struct DemosArgs {
  tasks::DemoConfig demo;
  int measure = 0;
  bool no_rgb = false;
  std::string device = "auto";
  std::string world_file;  // WorldConfig YAML ("" = the default world)
};

// The 200-seed style measurement: success rate and mean episode length, no rendering.
void Measure(const DemosArgs& a) {
  tasks::EnvConfig cfg;
  cfg.task = a.demo.task;
  if (!a.world_file.empty()) ApplyYamlFile(a.world_file, &cfg.world);
  tasks::Env env(cfg, nullptr);
  ProgressBar bar("expert " + env.task().name(), a.measure);
  int ok = 0;
  double steps = 0;
  std::vector<std::uint64_t> failed;
  for (int i = 0; i < a.measure; ++i) {
    const std::uint64_t seed = a.demo.seed_start + i;
    const tasks::ExpertEpisode ep =
        tasks::RunExpertEpisode(env, seed, 0, nullptr, a.demo.action_noise);
    if (ep.success) {
      ++ok;
      steps += ep.first_success_step;
    } else {
      failed.push_back(seed);
    }
    bar.Update(i + 1, Msg("success ", ok, "/", i + 1));
  }
  bar.Finish(Msg("success ", ok, "/", a.measure));
  nlohmann::json j = {{"task", env.task().name()},
                      {"control_mode", env.control_mode()},
                      {"seed_start", a.demo.seed_start},
                      {"episodes", a.measure},
                      {"action_noise", a.demo.action_noise},
                      {"world", a.world_file.empty() ? "default" : a.world_file},
                      {"success_rate", static_cast<double>(ok) / a.measure},
                      {"mean_steps_to_success", ok ? steps / ok : 0.0},
                      {"max_episode_steps", env.max_episode_steps()},
                      {"failed_seeds", failed}};
  std::printf("%s\n", j.dump().c_str());
}

void Run(const DemosArgs& a) {
  tasks::MakeTask(a.demo.task);  // unknown task: one-line error before anything else
  if (a.measure > 0) {
    tasks::CheckActionNoise(a.demo.action_noise);
    Measure(a);
    return;
  }
  tasks::DemoConfig demo = a.demo;
  if (!a.world_file.empty()) ApplyYamlFile(a.world_file, &demo.world);
  demo.Validate();
  tasks::CheckOutputFolder(demo.out_dir, demo.force);
  std::unique_ptr<sim::Renderer> renderer;
  if (!a.no_rgb) {
    sim::RendererConfig rc;
    rc.device = a.device;
    renderer = sim::Renderer::Create(rc);
  }
  ProgressBar bar("demos " + demo.task, demo.episodes);
  const tasks::DemoStats st = tasks::GenerateDemos(demo, renderer.get(), [&](int kept, int tried) {
    bar.Update(kept, Msg("success ", kept, "/", tried, " tried"));
  });
  bar.Finish(Msg("success ", st.kept, "/", st.tried, " tried"));
  nlohmann::json j = {{"file", st.h5_path},
                      {"episodes", st.kept},
                      {"seeds_tried", st.tried},
                      {"expert_success_rate", static_cast<double>(st.kept) / st.tried},
                      {"mean_steps", st.mean_steps},
                      {"seconds", st.seconds},
                      {"episodes_per_minute", st.kept / st.seconds * 60.0},
                      {"rgb", renderer != nullptr}};
  std::printf("%s\n", j.dump().c_str());
}

}  // namespace

void AddDemosCommand(CLI::App& app) {
  auto args = std::make_shared<DemosArgs>();
  auto* cmd = app.add_subcommand("demos", "generate scripted-expert demonstrations (HDF5 + JSON)");
  cmd->add_option("--task", args->demo.task, "task name: " + JoinNames(tasks::TaskNames()))
      ->required();
  cmd->add_option("--episodes", args->demo.episodes, "successful episodes to keep (default 50)");
  cmd->add_option("--out", args->demo.out_dir, "output folder");
  cmd->add_option("--seed-start", args->demo.seed_start,
                  "first episode seed (demonstration seeds stay < 10000)")
      ->check(kSeedValue);
  cmd->add_flag("--force", args->demo.force, "overwrite an existing output folder");
  cmd->add_option("--action-noise", args->demo.action_noise,
                  "DART noise: std of Gaussian noise on the executed arm actions (action units), "
                  "labels stay the expert's corrections (default 0 = off)");
  cmd->add_flag("--no-rgb", args->no_rgb, "store no images (no EGL needed)");
  cmd->add_option("--device", args->device, "render device: auto, software or an EGL index");
  cmd->add_option("--measure", args->measure,
                  "run the expert on this many seeds and print its success rate; writes nothing");
  cmd->add_option("--world", args->world_file,
                  "world settings (YAML of WorldConfig fields, e.g. "
                  "configs/world/maniskill_grip.yaml; default: the default world); the dataset "
                  "records them, and replay, training and evaluation take them from it");
  cmd->callback([args] {
    if (args->measure <= 0 && args->demo.out_dir.empty())
      throw InputError("demos: --out is required (or --measure N)");
    Run(*args);
  });
}

}  // namespace mtp::cli
