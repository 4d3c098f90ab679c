// `mtpbench eval`: rolls a trained checkpoint (or a TorchScript policy's spec,
// policy/torchscript/torchscript_policy.h) out in a task, one cell per sampling seed.
//   mtpbench eval --checkpoint CKPT --task T [--condition C] [--seeds 22,42,62] [--episodes N]
//       [--episode-steps N] [--first-env-seed S] [--batch B] [--out RECORD.json] [--video DIR
//       --video-episodes 0,3]
// Prints one summary line per seed and writes one record per seed (several seeds: RECORD.json
// becomes RECORD.seed<N>.json).
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "bench/cli/commands.h"
#include "bench/eval/record.h"
#include "bench/eval/rollout.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "common/files.h"
#include "common/progress.h"
#include "policy/checkpoint.h"
#include "policy/policy.h"
#include "policy/registry.h"
#include "policy/trainer.h"
#include "tasks/env.h"
#include "tasks/registry.h"

namespace mtp::cli {
namespace {

struct EvalArgs {
  std::string checkpoint, task, condition = "clean", out, video_dir;
  std::vector<int> seeds = {22, 42, 62};
  std::vector<int> video_episodes;
  eval::EvalSettings settings;
  bool force = false, no_progress = false;
};

std::string RecordPath(const EvalArgs& a, const eval::CellIdentity& id) {
  namespace fs = std::filesystem;
  if (a.out.empty()) return (fs::path("runs/eval") / eval::RecordFileName(id)).string();
  if (a.seeds.size() == 1) return a.out;
  fs::path p(a.out);
  const std::string stem = p.extension() == ".json" ? p.stem().string() : p.filename().string();
  return (p.parent_path() / Msg(stem, ".seed", id.sampling_seed, ".json")).string();
}

void RunEval(const EvalArgs& a) {
  namespace fs = std::filesystem;
  if (!fs::is_regular_file(a.checkpoint))
    throw InputError(Msg("--checkpoint '", a.checkpoint, "' does not exist"));
  tasks::EnvConfig ec;
  ec.task = a.task;
  ec.condition = a.condition;
  ec.Validate();
  a.settings.Validate();
  eval::CheckBatchMemory(a.settings, a.condition);
  if (a.seeds.empty()) throw InputError("--seeds: give at least one sampling seed");
  for (size_t i = 0; i < a.seeds.size(); ++i) {
    if (a.seeds[i] < 0) throw InputError(Msg("--seeds: ", a.seeds[i], " is negative"));
    if (std::find(a.seeds.begin(), a.seeds.begin() + i, a.seeds[i]) != a.seeds.begin() + i)
      throw InputError(Msg("--seeds: ", a.seeds[i], " is given twice"));
  }
  policy::CheckDevice(a.settings.device);
  const policy::CheckpointMeta meta = policy::ReadCheckpointMeta(a.checkpoint);
  if (!meta.config.task.empty() && meta.config.task != a.task)
    throw InputError(Msg("--checkpoint '", a.checkpoint, "' was trained on ", meta.config.task,
                         ", not --task ", a.task));
  if (policy::FindPolicy(meta.config.policy).family->trainable &&
      meta.step < meta.config.train.iterations)
    spdlog::warn("--checkpoint '{}' is trained to step {} of its {} (a training cut short)",
                 a.checkpoint, meta.step, meta.config.train.iterations);
  const std::string config_yaml = policy::StoredConfigText(meta.config);
  const std::string hash = eval::HashPolicyFile(a.checkpoint);
  // Every record's target is checked before any rollout.
  std::vector<eval::CellIdentity> ids;
  for (int seed : a.seeds) {
    eval::CellIdentity id;
    id.task = a.task;
    id.method = meta.config.policy;
    id.policy = meta.config.policy;
    id.condition = a.condition;
    id.sampling_seed = static_cast<std::uint64_t>(seed);
    const std::string path = RecordPath(a, id);
    CheckOutputFile(path, Msg("record '", path, "'"));
    if (fs::exists(path) && !a.force) {
      const auto rec = eval::ReadRecord(path);
      const auto made = policy::ReadStoredConfig(rec["policy_config"].get<std::string>(), path);
      if (rec["checkpoint"]["hash"] != hash ||
          policy::IdentityText(made) != policy::IdentityText(meta.config))
        throw InputError(Msg("record '", path, "' exists from another checkpoint or config; ",
                             "nothing was overwritten (pass --force)"));
    }
    ids.push_back(id);
  }
  if (!a.video_dir.empty()) CheckOutputFolder(a.video_dir, Msg("--video '", a.video_dir, "'"));
  auto policy = policy::LoadPolicy(a.checkpoint, at::Device(a.settings.device));
  for (const auto& id : ids) {
    eval::VideoOptions video;
    video.dir = a.video_dir;
    video.episodes = a.video_episodes;
    video.prefix = Msg(a.task, "_", a.condition, "_seed", id.sampling_seed, "_ep");
    const int steps = a.settings.episode_steps > 0
                          ? a.settings.episode_steps
                          : 2 * tasks::MakeTask(a.task)->max_episode_steps();
    ProgressBar bar(Msg("eval seed ", id.sampling_seed),
                    static_cast<long>(steps) * a.settings.episodes);
    const eval::CellSpec spec{a.task, a.condition, id.sampling_seed};
    const auto r = eval::RunCell(*policy, spec, a.settings, video, [&](long done, long, int s) {
      if (!a.no_progress) bar.Update(done, Msg("success ", s));
    });
    if (!a.no_progress) bar.Finish(Msg("success ", r.successes(), "/", r.episodes.size()));
    const std::string path = RecordPath(a, id);
    eval::WriteJsonAtomic(
        path, eval::MakeRecord(id, config_yaml, {a.checkpoint, hash, meta.step}, a.settings, r));
    std::printf("%s %s %s seed %llu: success %d/%d = %.3f (%.1f s, batch %d) -> %s\n",
                a.task.c_str(), id.policy.c_str(), a.condition.c_str(),
                static_cast<unsigned long long>(id.sampling_seed), r.successes(),
                static_cast<int>(r.episodes.size()),
                static_cast<double>(r.successes()) / r.episodes.size(), r.wall_seconds, r.batch,
                path.c_str());
    std::fflush(stdout);
  }
}

}  // namespace

void AddEvalCommand(CLI::App& app) {
  auto args = std::make_shared<EvalArgs>();
  auto* cmd = app.add_subcommand("eval", "roll a trained policy out in a task (one cell per seed)");
  cmd->add_option("--checkpoint", args->checkpoint,
                  "checkpoint written by train, or a TorchScript policy's spec (SPEC.yaml)")
      ->required();
  cmd->add_option("--task", args->task, "task, e.g. PushCube")->required();
  cmd->add_option("--condition", args->condition, "visual condition of the policy camera")
      ->capture_default_str();
  cmd->add_option("--seeds", args->seeds, "sampling seeds, comma separated")
      ->delimiter(',')
      ->check(kSeedValue)
      ->capture_default_str();
  cmd->add_option("--episodes", args->settings.episodes, "episodes per seed")
      ->capture_default_str();
  cmd->add_option("--episode-steps", args->settings.episode_steps,
                  "control steps per episode (0 = 2 x the task's max)")
      ->capture_default_str();
  cmd->add_option("--first-env-seed", args->settings.first_env_seed,
                  "environment seed of episode 0 (episode i: + i; demonstrations use 0, 1, ...)")
      ->check(kSeedValue)
      ->capture_default_str();
  cmd->add_option("--batch", args->settings.batch,
                  "episodes stepped in lockstep (0 = all, at most 100)")
      ->capture_default_str();
  cmd->add_option("--threads", args->settings.threads,
                  "torch intra-op threads (0 = libtorch default)")
      ->capture_default_str();
  cmd->add_option("--device", args->settings.device, "cpu | cuda | cuda:N")->capture_default_str();
  cmd->add_option("--egl-device", args->settings.egl_device, "EGL device")->capture_default_str();
  cmd->add_option(
      "--out", args->out,
      "record file (several seeds: RECORD.seed<N>.json; default runs/eval/<cell>.json)");
  cmd->add_option("--video", args->video_dir, "folder for MP4s of --video-episodes");
  cmd->add_option("--video-episodes", args->video_episodes, "episode indices to record")
      ->delimiter(',');
  cmd->add_flag("--force", args->force, "overwrite a record from another checkpoint/config");
  cmd->add_flag("--no-progress", args->no_progress, "no progress bar");
  cmd->callback([args] { RunEval(*args); });
}

}  // namespace mtp::cli
