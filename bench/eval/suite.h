// Suites (configs/suites/*.yaml): which tasks, methods (policy + preset + config overrides),
// conditions and sampling seeds to evaluate, with the demonstrations and training seed the
// checkpoints come from. RunSuite does everything missing, in order (demonstrations, training,
// evaluation cells, tables, plots) and skips what is done, so a run killed at any point and
// restarted ends with exactly the records of an uninterrupted run. Started by an MPI launcher
// with more than one rank (`mpirun -np N mtpbench suite ...`), rank 0 hands the jobs of the same
// plan (bench/eval/job_graph.h) to free ranks; every rank writes the same atomic outputs.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bench/eval/rollout.h"
#include "sim/world_config.h"

namespace mtp {
class ConfigFields;
}

namespace mtp::eval {

// One row of the tables: a registered policy on a preset, optionally with config overrides.
struct SuiteMethod {
  std::string name;            // unique within the suite; "" = the policy name
  std::string policy;          // a registered policy or variant (policy/registry.h)
  std::string preset = "cpu";  // configs/presets/<preset>.yaml
  std::string overrides_yaml;  // `overrides:` map, as YAML text ("" = none)
  // A policy file evaluated as it is instead of a checkpoint the suite trains: a checkpoint
  // trained elsewhere or a TorchScript policy's spec (policy/torchscript/torchscript_policy.h),
  // as given or relative to the suite file. `policy` is then the file's (it may be left out).
  std::string checkpoint;
  std::string label;      // row label in tables; "" = name
  std::string paper;      // the paper's row label in its table ("" = none)
  double figure_x = 0.0;  // x value on the suite's figure (flow steps T); 0 = not on it
  void Describe(ConfigFields* f);
};

struct Suite {
  std::string name;   // results/<name>/ by default
  std::string table;  // the paper's table id for paper rows: I, II, III, IV, V, Fig5, "" = none
  std::string title;  // heading of the generated tables
  std::vector<std::string> tasks;
  std::vector<SuiteMethod> methods;
  std::vector<std::string> conditions = {"clean"};
  std::vector<int> seeds = {22, 42, 62};  // sampling seeds
  int episodes = 50;                      // per cell
  int episode_steps = 0;                  // 0 = 2 x the task's max episode steps
  int batch = 0;  // environments stepped in lockstep; 0 = all episodes of a cell
  // Episode i of a cell runs on env seed first_env_seed + i: 10000+ are seeds no demonstration
  // was made on; 0 evaluates on the demonstrations' own seeds (how well a policy fits them).
  std::uint64_t first_env_seed = 10000;
  int demos = 50;                   // demonstrations per task
  int train_seed = 42;              // train.seed of every checkpoint
  int iterations = 0;               // > 0 overrides every preset's train.iterations
  std::vector<int> video_episodes;  // episodes of every cell written as MP4 (none by default)
  // Paired differences the tables show, each [a, b] by method name: a's success minus b's per
  // task and over the mean, with bootstrap intervals; none: the best mean minus every other.
  std::vector<std::vector<std::string>> differences;
  // Results folders of other suites whose records stand for cells of this one (a row that is
  // another suite's policy, as Table V's MTP is Table I's): a bare name is the folder of that
  // name beside this suite's results folder (else results/<name> in the working folder), any
  // other value a path. A record is taken for a missing cell of the same task, condition and
  // sampling seed when its policy config (identity), demonstration count, checkpoint and
  // evaluation settings are what this cell's would be: it is copied in under this suite's cell
  // block, its provenance naming where it came from, instead of training and evaluating again.
  std::vector<std::string> reuse;
  // World settings (a YAML of sim::WorldConfig fields, e.g. configs/world/maniskill_grip.yaml,
  // relative to the working folder or the repository root); "" = the default world. The
  // demonstrations are made, and every policy is trained and evaluated, in it.
  std::string world;
  sim::WorldConfig world_config;  // read from `world` (not a YAML key)
  std::string source;             // the file it was read from (not a YAML key)
  void Describe(ConfigFields* f);
  EvalSettings Settings() const;
};

// Reads and validates a suite: unknown keys, tasks, policies, presets, conditions, duplicate
// method names and bad counts are InputErrors naming the file and the key/value.
Suite ReadSuite(const std::string& path);

struct SuiteOptions {
  std::string out_dir;     // records, tables, plots; "" = results/<suite name>
  std::string store_dir;   // demonstrations and checkpoints shared by suites; "" = <out>/../store
  bool plan_only = false;  // print the plan with time estimates and stop
  int plan_ranks = 1;      // with plan_only: simulate the schedule of the missing jobs on N ranks
  bool force = false;      // redo cells whose record disagrees with its checkpoint/config
  bool progress = true;
  int threads = 1;  // torch intra-op threads for evaluation (EvalSettings::threads)
  std::string egl_device = "auto";
};

// What RunSuite did (or would do, with plan_only).
struct SuiteSummary {
  int demos_made = 0, trainings_run = 0, cells_run = 0, cells_skipped = 0;
  double estimated_seconds = 0.0;  // of the work that was missing at the start
  double seconds = 0.0;
  std::string out_dir;
  bool root = true;  // false on MPI ranks other than 0 (they print no summary)
};

// Runs (or plans) the suite. All inputs and all existing records are checked before any work.
SuiteSummary RunSuite(const Suite& suite, const SuiteOptions& options);

// The checkpoint path of (task, method) in `store_dir`:
// checkpoints/<task>/<policy>_<preset>_<hash>_d<demos>_s<train seed>.ckpt, the hash being that of
// policy::IdentityText of the fully built config. If that file does not exist but a checkpoint
// with the same prefix and suffix stores a config of the same identity (one named before a
// speed-only field existed), that one is returned, so adding such a field retrains nothing.
std::string CheckpointPath(const std::string& store_dir, const Suite& suite,
                           const SuiteMethod& method, const std::string& task);
// The demonstration folder of `task` with `demos` episodes made in `world`, in `store_dir`:
// demos/<task>_n<demos>, with _w<hash of the world's settings> unless the world is the one
// files without world settings are of (sim::StoredWorldDefaults).
std::string DemosDir(const std::string& store_dir, const std::string& task, int demos,
                     const sim::WorldConfig& world);

}  // namespace mtp::eval
