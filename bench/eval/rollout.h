// The evaluation runner's core: one cell = (task, policy, condition, sampling seed) =
// `episodes` episodes, episode i on env seed first_env_seed + i,
// each `episode_steps` control steps long with no early reset, the condition applied to the
// policy camera only. Episodes run as batches of environments stepped in lockstep, with one
// batched policy call per chunk boundary; episode i draws all of its policy noise from its own
// generator MakeGenerator(EpisodeNoiseSeed(sampling seed, i)), so its outcome does not depend on
// which episodes share its batch (up to the floating point of batched matmuls).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "common/machine.h"

namespace mtp {
class ConfigFields;
}
namespace mtp::policy {
class Policy;
}

namespace mtp::eval {

// How a cell is run. Every field except `threads` and `device` can change outcomes and is part of
// a record's identity.
struct EvalSettings {
  int episodes = 50;      // per cell
  int episode_steps = 0;  // control steps per episode; 0 = 2 x max_episode_steps
  int batch = 0;  // environments stepped in lockstep; 0 = all episodes, at most kMaxDefaultBatch
  std::uint64_t first_env_seed = 10000;  // episode i uses first_env_seed + i
  // torch intra-op threads (0 = leave libtorch's default). 1 by default: on the shared 2-core
  // machine a batch-50 FP cpu cell took 34.8 s with 1 thread and 58.7 s with 2 (OpenMP
  // barriers stall while physics and rendering hold a core).
  int threads = 1;
  std::string device = "cpu";       // torch device of the policy
  std::string egl_device = "auto";  // RendererConfig::device
  void Describe(ConfigFields* f);
  // InputError naming the bad field.
  void Validate() const;
};

// What `batch: 0` becomes when a cell has more episodes: memory grows with every environment
// stepped at once (its renderer targets, frames and flow history), so the default stays
// bounded whatever the episode count.
inline constexpr int kMaxDefaultBatch = 100;
// The most episodes one cell (one record) and the most environments one batch may hold.
inline constexpr int kMaxEpisodes = 100000;
inline constexpr int kMaxBatch = 1000;
// The environments a cell of `settings` steps in lockstep: `batch` if > 0, else every episode
// up to kMaxDefaultBatch; never more than `episodes`.
int ResolvedBatch(const EvalSettings& settings);

// What a cell of `settings` under `condition` needs in memory: the process (~350 MB: libtorch,
// the policy) plus every environment of its batch (measured, FP cpu on PushCube: 7 MB each, 14
// MB under static_distractors, whose environments each hold a renderer). InputError with the
// estimate when it exceeds `available_mb` (default: what this machine has available now).
void CheckBatchMemory(const EvalSettings& settings, const std::string& condition,
                      long available_mb = AvailableMemoryMb());

// One episode's outcome. "Normalised return" is the mean over the episode's steps of the task's
// normalized_reward (dense reward / max reward), so it lies in [0, 1] whatever the length.
struct EpisodeOutcome {
  int index = 0;  // within the cell
  std::uint64_t env_seed = 0;
  bool success_once = false;    // success at any step: the protocol's metric
  bool success_at_end = false;  // success at the last step
  int first_success_step = -1;  // 1-based, -1 if never
  double normalized_return = 0.0;
  int steps = 0;
  double wall_seconds = 0.0;  // the batch's wall time / its size (episodes run together)
};

struct CellSpec {
  std::string task;
  std::string condition = "clean";
  std::uint64_t sampling_seed = 42;
};

struct CellResult {
  std::vector<EpisodeOutcome> episodes;
  int episode_steps = 0;        // resolved
  int batch = 0;                // resolved
  double wall_seconds = 0.0;    // whole cell
  double policy_seconds = 0.0;  // inside SelectActions
  int64_t chunks = 0;           // batched chunk predictions
  int successes() const;
};

// Video of chosen episodes: human camera | policy camera, one frame per control step.
struct VideoOptions {
  std::string dir;            // "" = no video
  std::vector<int> episodes;  // episode indices of the cell to record
  std::string prefix = "ep";  // files DIR/<prefix>_<index>.mp4
};

// Called after every batch step: (episode-steps done, episode-steps total, successes so far).
using CellProgress = std::function<void(long done, long total, int successes)>;

// The seed of episode `episode`'s noise generator in a cell of `sampling_seed` (a 64-bit mix of
// both, so neighbouring seeds and episodes give unrelated streams).
std::uint64_t EpisodeNoiseSeed(std::uint64_t sampling_seed, int episode);

// Runs one cell with `policy` (a loaded checkpoint). Renderers are created here: one shared by the
// batch when every env's scene is the same, one per env when the condition adds per-episode
// bodies (static_distractors). InputError for a bad task/condition/settings; SystemError without
// EGL. A policy with needs_gt_flow() gets the renderer's exact flow every step.
CellResult RunCell(policy::Policy& policy, const CellSpec& cell, const EvalSettings& settings,
                   const VideoOptions& video = {}, const CellProgress& progress = {});

}  // namespace mtp::eval
