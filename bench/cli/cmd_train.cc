// `mtpbench train`: trains a registered policy on a demonstration dataset.
//   mtpbench train --policy dp --task PushCube --preset quick --data demos/PushCube
//       --out runs/PushCube/dp.ckpt [--resume | --force] [--iterations N] [--device cpu|cuda]
//       [--config FILE]
//   mtpbench train --list      (every registered policy with its one-line description)
// The config is built as: defaults < preset file < the policy variant's values < --config FILE
// < --iterations. The run writes CKPT, CKPT.config.yaml (the fully expanded config) and
// CKPT.log.csv; a JSON summary goes to stdout.
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "bench/cli/commands.h"
#include "bench/eval/gt_flow.h"
#include "common/error.h"
#include "common/files.h"
#include "policy/config.h"
#include "policy/registry.h"
#include "policy/trainer.h"
#include "tasks/dataset_reader.h"

namespace mtp::cli {
namespace {

struct TrainArgs {
  std::string policy, task, preset = "quick", data, out, device = "cpu", config_file;
  std::string egl_device = "auto";
  int iterations = 0;
  bool iterations_given = false;  // --iterations was on the command line
  int max_episodes = -1;
  bool resume = false;
  bool force = false;
  bool no_progress = false;
  bool list = false;
};

// DIR is the .h5 itself, or a folder holding exactly one trajectory*.h5 (directly or under
// DIR/<task>/).
std::string FindDataset(const std::string& dir, const std::string& task) {
  namespace fs = std::filesystem;
  if (fs::is_regular_file(dir)) return dir;
  if (!fs::is_directory(dir)) throw InputError(Msg("--data '", dir, "' does not exist"));
  for (const fs::path& folder : {fs::path(dir), fs::path(dir) / task}) {
    if (!fs::is_directory(folder)) continue;
    std::vector<std::string> found;
    for (const auto& entry : fs::directory_iterator(folder)) {
      const std::string name = entry.path().filename().string();
      if (entry.is_regular_file() && name.rfind("trajectory", 0) == 0 &&
          entry.path().extension() == ".h5") {
        found.push_back(entry.path().string());
      }
    }
    if (found.size() == 1) return found[0];
    if (found.size() > 1) {
      throw InputError(Msg("--data '", folder.string(), "' holds ", found.size(),
                           " trajectory .h5 files; pass the one to use"));
    }
  }
  throw InputError(Msg("--data '", dir, "' holds no trajectory*.h5 (run `mtpbench demos` first)"));
}

std::string PolicyList() {
  std::string s = "Registered policies and variants:\n";
  for (const auto& p : policy::RegisteredPolicies()) {
    s += Msg("  ", p.name, std::string(22 - std::min<size_t>(21, p.name.size()), ' '),
             p.description, "\n");
  }
  s += "Presets (configs/presets):";
  for (const auto& n : policy::PresetNames()) s += " " + n;
  return s;
}

void RunTrain(const TrainArgs& a) {
  if (a.list) {
    std::printf("%s\n", PolicyList().c_str());
    return;
  }
  for (const auto& [value, flag] : {std::pair{&a.policy, "--policy"},
                                    {&a.task, "--task"},
                                    {&a.data, "--data"},
                                    {&a.out, "--out"}}) {
    if (value->empty()) throw InputError(Msg("train: ", flag, " is required (or use --list)"));
  }
  // Checked before any work: a value the preset would silently replace, and a finished run.
  if (a.iterations_given && a.iterations < 1)
    throw InputError(Msg("--iterations must be >= 1, got ", a.iterations));
  if (a.max_episodes == 0 || a.max_episodes < -1)
    throw InputError(Msg("--max-episodes must be >= 1 (or -1: all), got ", a.max_episodes));
  if (a.resume && a.force) throw InputError("--resume and --force exclude each other");
  CheckOutputFile(a.out, Msg("--out '", a.out, "'"));
  if (!a.resume && !a.force && std::filesystem::exists(a.out))
    throw InputError(Msg("--out '", a.out,
                         "' exists: pass --resume to continue it or --force to train it anew"));
  policy::ConfigLayers layers;
  layers.policy = a.policy;
  layers.preset = a.preset;
  layers.config_file = a.config_file;
  layers.iterations = a.iterations;
  layers.task = a.task;
  const policy::PolicyConfig config = policy::BuildConfig(layers);
  policy::CheckDevice(a.device);

  tasks::ReadOptions read;
  read.expect_task = a.task;
  read.max_episodes = a.max_episodes;
  tasks::Dataset dataset = tasks::ReadDataset(FindDataset(a.data, a.task), read);
  // Ground-truth flow is not in the file: replay the episodes through the renderer.
  if (config.HasTemporalStream() && config.optical_flow.ground_truth())
    eval::AttachGroundTruthFlow(&dataset, a.egl_device);

  policy::TrainOptions options;
  options.out_path = a.out;
  options.resume = a.resume;
  options.device = a.device;
  options.progress = !a.no_progress;
  const auto s = policy::Train(config, dataset, options);
  nlohmann::json j = {{"checkpoint", a.out},
                      {"config", a.out + ".config.yaml"},
                      {"log", a.out + ".log.csv"},
                      {"policy", a.policy},
                      {"task", a.task},
                      {"preset", a.preset},
                      {"start_step", s.start_step},
                      {"end_step", s.end_step},
                      {"first_loss", s.first_loss},
                      {"last_loss", s.last_loss},
                      {"seconds", s.seconds},
                      {"samples_per_second", s.samples_per_second},
                      {"stage_seconds",
                       {{"data", s.stages.data},
                        {"forward", s.stages.forward},
                        {"backward", s.stages.backward},
                        {"optimizer", s.stages.optimizer},
                        {"ema", s.stages.ema}}}};
  std::printf("%s\n", j.dump().c_str());
}

}  // namespace

void AddTrainCommand(CLI::App& app) {
  auto args = std::make_shared<TrainArgs>();
  auto* cmd = app.add_subcommand("train", "train a policy on a demonstration dataset");
  cmd->add_flag("--list", args->list, "print every registered policy with its description");
  cmd->add_option("--policy", args->policy, "policy or variant name (listed below)");
  cmd->add_option("--task", args->task, "task of the dataset, e.g. PushCube");
  cmd->add_option("--preset", args->preset, "paper | cpu | quick (configs/presets)")
      ->capture_default_str();
  cmd->add_option("--data", args->data, "folder with the trajectory .h5 (or the file)");
  cmd->add_option("--out", args->out, "checkpoint file to write");
  cmd->add_flag("--resume", args->resume, "continue from --out exactly where it stopped");
  cmd->add_option("--iterations", args->iterations, "override the preset's train.iterations (>= 1)")
      ->each([args](const std::string&) { args->iterations_given = true; });
  cmd->add_flag("--force", args->force, "overwrite an existing --out (without it train refuses)");
  cmd->add_option("--device", args->device, "cpu | cuda | cuda:N")->capture_default_str();
  cmd->add_option("--egl-device", args->egl_device,
                  "EGL device for replaying demonstrations (ground-truth-flow policies)")
      ->capture_default_str();
  cmd->add_option("--config", args->config_file, "YAML overrides applied over the preset");
  cmd->add_option("--max-episodes", args->max_episodes, "use only the first N episodes (-1: all)");
  cmd->add_flag("--no-progress", args->no_progress, "no progress bar");
  cmd->footer(PolicyList());
  cmd->callback([args] { RunTrain(*args); });
}

}  // namespace mtp::cli
