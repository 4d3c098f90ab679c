#include "bench/eval/suite.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>
#include <tuple>

#include "bench/eval/gt_flow.h"
#include "bench/eval/job_graph.h"
#include "bench/eval/mpi_comm.h"
#include "bench/eval/plot.h"
#include "bench/eval/record.h"
#include "bench/eval/store_names.h"
#include "bench/eval/tables.h"
#include "common/config.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "common/exit_code.h"
#include "common/files.h"
#include "common/machine.h"
#include "common/progress.h"
#include "policy/checkpoint.h"
#include "policy/config.h"
#include "policy/policy.h"
#include "policy/registry.h"
#include "policy/trainer.h"
#include "sim/render/renderer.h"
#include "tasks/dataset_reader.h"
#include "tasks/demos.h"
#include "tasks/env.h"
#include "tasks/registry.h"

namespace mtp::eval {
namespace fs = std::filesystem;

void SuiteMethod::Describe(ConfigFields* f) {
  f->Add("name", &name);
  f->Add("policy", &policy);
  f->Add("preset", &preset);
  f->AddCustom(
      "overrides",
      [this](const YAML::Node& node, const std::string& where) {
        if (!node.IsMap() && !node.IsNull())
          throw InputError(Msg("config key '", where, "' must be a map of policy config keys"));
        YAML::Emitter e;
        e << YAML::Flow << node;
        overrides_yaml = node.IsNull() ? "" : e.c_str();
      },
      [this] {
        return overrides_yaml.empty() ? YAML::Node(YAML::NodeType::Map)
                                      : YAML::Load(overrides_yaml);
      });
  f->Add("checkpoint", &checkpoint);
  f->Add("label", &label);
  f->Add("paper", &paper);
  f->Add("figure_x", &figure_x);
}

void Suite::Describe(ConfigFields* f) {
  f->Add("name", &name);
  f->Add("table", &table);
  f->Add("title", &title);
  f->Add("tasks", &tasks);
  f->AddCustom(
      "methods",
      [this](const YAML::Node& node, const std::string& where) {
        if (!node.IsSequence())
          throw InputError(Msg("config key '", where, "' must be a list of methods"));
        methods.clear();
        for (size_t i = 0; i < node.size(); ++i) {
          SuiteMethod m;
          ApplyYaml(node[i], &m, Msg(where, "[", i, "]"));
          methods.push_back(m);
        }
      },
      [this] {
        YAML::Node list(YAML::NodeType::Sequence);
        for (auto m : methods) list.push_back(FieldsOf(&m).ToYaml());
        return list;
      });
  f->Add("conditions", &conditions);
  f->Add("seeds", &seeds);
  f->Add("episodes", &episodes);
  f->Add("episode_steps", &episode_steps);
  f->Add("batch", &batch);
  f->Add("first_env_seed", &first_env_seed);
  f->Add("demos", &demos);
  f->Add("train_seed", &train_seed);
  f->Add("iterations", &iterations);
  f->Add("video_episodes", &video_episodes);
  f->Add("world", &world);
}

EvalSettings Suite::Settings() const {
  EvalSettings s;
  s.episodes = episodes;
  s.episode_steps = episode_steps;
  s.batch = batch;
  s.first_env_seed = first_env_seed;
  return s;
}

namespace {

bool Contains(const std::vector<std::string>& v, const std::string& x) {
  return std::find(v.begin(), v.end(), x) != v.end();
}

// The fully built (not yet trained) config of a method on a task.
policy::PolicyConfig MethodConfig(const Suite& suite, const SuiteMethod& m,
                                  const std::string& task) {
  policy::ConfigLayers layers;
  layers.policy = m.policy;
  layers.preset = m.preset;
  layers.overrides_yaml = m.overrides_yaml;
  layers.iterations = suite.iterations;
  layers.task = task;
  policy::PolicyConfig c = policy::BuildConfig(layers);
  c.train.seed = static_cast<std::uint64_t>(suite.train_seed);
  c.world = suite.world_config;
  return c;
}

// InputError naming the list and the position of the first value it holds twice (a repeated
// seed, task or condition would run its cells twice into one record).
template <typename T>
void RejectRepeats(const std::string& list, const std::vector<T>& values) {
  for (size_t i = 0; i < values.size(); ++i)
    if (std::find(values.begin(), values.begin() + i, values[i]) != values.begin() + i)
      throw InputError(Msg(list, "[", i, "]: '", values[i], "' is given twice"));
}

// A method evaluated from a given file: the file exists (resolved against the suite's folder
// when it is not found as given) and reads, and its task and world are the suite's.
void ValidateFileMethod(Suite* s, SuiteMethod* m, size_t i) {
  const std::string where = Msg("methods[", i, "].checkpoint");
  const fs::path given(m->checkpoint);
  if (!fs::exists(given) && given.is_relative() && !s->source.empty())
    m->checkpoint = (fs::path(s->source).parent_path() / given).string();
  if (!fs::is_regular_file(m->checkpoint))
    throw InputError(Msg(where, ": '", given.string(), "' is not a file"));
  if (!m->overrides_yaml.empty())
    throw InputError(Msg("methods[", i, "].overrides: a method evaluated from a file takes none ",
                         "(the file holds its config)"));
  policy::CheckpointMeta meta;
  try {
    meta = policy::ReadCheckpointMeta(m->checkpoint);
  } catch (const InputError& e) {
    throw InputError(Msg(where, ": ", e.what()));
  }
  if (m->policy.empty()) m->policy = meta.config.policy;
  if (m->policy != meta.config.policy)
    throw InputError(Msg("methods[", i, "].policy: '", m->policy, "', but its checkpoint is a '",
                         meta.config.policy, "' policy"));
  for (const auto& task : s->tasks)
    if (!meta.config.task.empty() && task != meta.config.task)
      throw InputError(Msg(where, ": '", given.string(), "' was made for ", meta.config.task,
                           ", and the suite's tasks include ", task));
  if (!sim::SameWorld(meta.config.world, s->world_config))
    throw InputError(Msg(where, ": '", given.string(), "' was made in another world than the ",
                         "suite's (world: '", s->world, "')"));
}

void ValidateSuite(Suite* s) {
  if (s->name.empty()) throw InputError("name: missing (the suite's name, e.g. quick)");
  for (char c : s->name)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-'))
      throw InputError(Msg("name: '", s->name, "' may only hold letters, digits, '_' and '-'"));
  if (s->tasks.empty()) throw InputError("tasks: the list is empty");
  const auto task_names = tasks::TaskNames();
  for (size_t i = 0; i < s->tasks.size(); ++i)
    if (!Contains(task_names, s->tasks[i]))
      throw InputError(UnknownName("task", s->tasks[i], task_names, Msg("tasks[", i, "]")));
  RejectRepeats("tasks", s->tasks);
  if (s->methods.empty()) throw InputError("methods: the list is empty");
  const auto policies = policy::PolicyNames();
  const auto presets = policy::PresetNames();
  std::set<std::string> names;
  for (size_t i = 0; i < s->methods.size(); ++i) {
    SuiteMethod& m = s->methods[i];
    if (!m.checkpoint.empty()) ValidateFileMethod(s, &m, i);
    if (m.policy.empty()) throw InputError(Msg("methods[", i, "].policy: missing"));
    if (!Contains(policies, m.policy))
      throw InputError(UnknownName("policy", m.policy, policies, Msg("methods[", i, "].policy")));
    if (m.checkpoint.empty() && !policy::FindPolicy(m.policy).trainable)
      throw InputError(Msg("methods[", i, "].policy: '", m.policy, "' is not trained by a suite: ",
                           "give its file as checkpoint: (a TorchScript spec, SPEC.yaml)"));
    if (!Contains(presets, m.preset))
      throw InputError(UnknownName("preset", m.preset, presets, Msg("methods[", i, "].preset")));
    if (!std::isfinite(m.figure_x))
      throw InputError(Msg("methods[", i, "].figure_x: must be a finite number"));
    if (s->iterations > 0 && !m.overrides_yaml.empty()) {
      const YAML::Node o = YAML::Load(m.overrides_yaml);
      if (o.IsMap() && o["train"] && o["train"].IsMap() && o["train"]["iterations"])
        throw InputError(Msg("methods[", i, "].overrides.train.iterations: the suite's ",
                             "iterations: ", s->iterations, " would replace it; give one of them"));
    }
    if (m.name.empty()) m.name = m.policy;
    if (!names.insert(m.name).second)
      throw InputError(Msg("methods[", i, "].name: '", m.name, "' is used twice"));
    try {
      if (m.checkpoint.empty()) MethodConfig(*s, m, s->tasks[0]);
    } catch (const InputError& e) {
      throw InputError(Msg("methods[", i, "] (", m.name, "): ", e.what()));
    }
  }
  if (s->conditions.empty()) throw InputError("conditions: the list is empty");
  const auto conds = tasks::ConditionNames();
  for (size_t i = 0; i < s->conditions.size(); ++i)
    if (!Contains(conds, s->conditions[i]))
      throw InputError(
          UnknownName("condition", s->conditions[i], conds, Msg("conditions[", i, "]")));
  RejectRepeats("conditions", s->conditions);
  if (s->seeds.empty()) throw InputError("seeds: the list is empty");
  for (size_t i = 0; i < s->seeds.size(); ++i)
    if (s->seeds[i] < 0) throw InputError(Msg("seeds[", i, "]: must be >= 0, got ", s->seeds[i]));
  RejectRepeats("seeds", s->seeds);
  if (s->demos < 1) throw InputError(Msg("demos: must be >= 1, got ", s->demos));
  if (s->iterations < 0) throw InputError(Msg("iterations: must be >= 0, got ", s->iterations));
  if (s->train_seed < 0) throw InputError(Msg("train_seed: must be >= 0, got ", s->train_seed));
  s->Settings().Validate();
  for (const auto& c : s->conditions) CheckBatchMemory(s->Settings(), c);
  for (int e : s->video_episodes)
    if (e < 0 || e >= s->episodes)
      throw InputError(Msg("video_episodes: ", e, " is outside 0..", s->episodes - 1));
}

}  // namespace

Suite ReadSuite(const std::string& path) {
  Suite s;
  const std::string what = Msg("suite '", path, "'");
  YAML::Node node;
  try {
    node = LoadYamlFile(path);
  } catch (const InputError& e) {
    throw InputError(Msg(what, ": ", e.what()));
  }
  ApplyYaml(node, &s, what);
  s.source = path;
  try {
    if (!s.world.empty()) {
      // As given, else from the repository root (the shipped configs/world/*.yaml).
      const std::string file = fs::exists(s.world) || fs::path(s.world).is_absolute()
                                   ? s.world
                                   : ProjectRoot() + "/" + s.world;
      if (!fs::is_regular_file(file))
        throw InputError(Msg("world: '", s.world, "' is not a file (a YAML of world settings, ",
                             "e.g. configs/world/maniskill_grip.yaml)"));
      ApplyYamlFile(file, &s.world_config);
      s.world_config.Validate();
    }
    ValidateSuite(&s);
  } catch (const InputError& e) {
    throw InputError(Msg(what, ": ", e.what()));
  }
  return s;
}

std::string DemosDir(const std::string& store_dir, const std::string& task, int demos,
                     const sim::WorldConfig& world) {
  const std::string mark = sim::SameWorld(world, sim::StoredWorldDefaults())
                               ? ""
                               : "_w" + HashText(ToYamlText(world)).substr(0, 8);
  return (fs::path(store_dir) / "demos" / Msg(task, "_n", demos, mark)).string();
}

namespace {

// A stored config as the planned one is compared with: training fills the dimensions in from
// the data, so a planned 0 ("from the data") matches any stored value.
policy::PolicyConfig AsPlanned(policy::PolicyConfig stored, const policy::PolicyConfig& planned) {
  if (planned.action_dim == 0) stored.action_dim = 0;
  if (planned.state_dim == 0) stored.state_dim = 0;
  return stored;
}

}  // namespace

std::string CheckpointPath(const std::string& store_dir, const Suite& suite,
                           const SuiteMethod& method, const std::string& task) {
  const policy::PolicyConfig config = MethodConfig(suite, method, task);
  const std::string identity = policy::IdentityText(config);
  const fs::path dir = fs::path(store_dir) / "checkpoints" / task;
  const CheckpointName want{method.policy, method.preset, HashText(identity).substr(0, 10),
                            suite.demos, suite.train_seed};
  const fs::path canonical = dir / want.File();
  if (fs::exists(canonical)) return canonical.string();
  std::vector<std::string> same;  // checkpoints of this identity under another name
  std::error_code ec;
  for (auto it = fs::directory_iterator(dir, ec); !ec && it != fs::directory_iterator();
       it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const auto n = CheckpointName::Parse(name);
    if (!n || name != n->File() || n->policy != want.policy || n->preset != want.preset ||
        n->demos != want.demos || n->seed != want.seed)
      continue;
    const std::string sidecar = it->path().string() + ".config.yaml";
    if (!fs::exists(sidecar)) continue;
    try {
      std::ifstream in(sidecar);
      std::stringstream text;
      text << in.rdbuf();
      // Empty (cut short while written): it would read as all defaults, not as its training.
      if (text.str().empty()) continue;
      const policy::PolicyConfig stored = policy::ReadStoredConfig(text.str(), sidecar);
      if (policy::IdentityText(AsPlanned(stored, config)) == identity)
        same.push_back(it->path().string());
    } catch (const InputError& e) {
      spdlog::warn("ignoring checkpoint '{}': {}", it->path().string(), e.what());
    }
  }
  if (same.empty()) return canonical.string();
  std::sort(same.begin(), same.end());
  return same.front();
}

namespace {

using Clock = std::chrono::steady_clock;

// The demonstration file inside a finished demos folder ("" if the folder is absent).
std::string DemosFile(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return "";
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind("trajectory", 0) == 0 && e.path().extension() == ".h5") return e.path().string();
  }
  return "";
}

// Measured costs for the plan: from earlier records and training logs under `results_root`,
// else defaults measured on the 2-core build machine (docs/eval.md).
struct CostModel {
  static std::string Key(const std::string& policy, const std::string& preset) {
    return policy + "/" + preset;
  }
  std::map<std::string, double> eval_step;   // Key -> s per episode-step of a cell
  std::map<std::string, double> train_step;  // Key -> s per training step
  double EvalStep(const std::string& policy, const std::string& preset) const {
    auto it = eval_step.find(Key(policy, preset));
    if (it != eval_step.end()) return it->second;
    // 2-core defaults: batch-50 cells, FP/MTP 10 Euler steps, DP 100 DDPM steps.
    const bool cpu = preset != "quick";
    const bool ddpm = policy.rfind("dp", 0) == 0;
    return (cpu ? 0.004 : 0.002) * (ddpm ? 6.0 : 1.0) + 0.0012;
  }
  double TrainStep(const std::string& policy, const std::string& preset) const {
    auto it = train_step.find(Key(policy, preset));
    if (it != train_step.end()) return it->second;
    if (preset != "quick" && preset != "cpu") return 30.0;
    // quick and cpu share their networks (batch 32, one thread): DP/FP/ACT 0.07-0.11 s, the
    // temporal-stream policies (T = 8 flows per sample through the flow encoder) ~0.3 s.
    return policy::FindPolicy(policy).temporal_stream ? 0.3 : 0.1;
  }
};

CostModel MeasureCosts(const std::string& results_root, const std::string& store_dir) {
  CostModel m;
  std::map<std::string, std::pair<double, double>> eval_sum;  // key -> (seconds, steps)
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(results_root, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    const fs::path p = it->path();
    if (p.extension() != ".json" || p.parent_path().filename() != "records") continue;
    try {
      const auto j = ReadRecord(p.string());
      const std::string key = CostModel::Key(j["cell"]["policy"].get<std::string>(),
                                             j["cell"]["preset"].get<std::string>());
      auto& s = eval_sum[key];
      s.first += j["provenance"]["wall_seconds"].get<double>();
      s.second +=
          j["settings"]["episodes"].get<double>() * j["settings"]["episode_steps"].get<double>();
    } catch (const std::exception&) {
    }
  }
  for (const auto& [k, v] : eval_sum)
    if (v.second > 0) m.eval_step[k] = v.first / v.second;
  std::map<std::string, std::pair<double, double>> train_sum;  // key -> (seconds, steps)
  for (auto it = fs::recursive_directory_iterator(fs::path(store_dir) / "checkpoints", ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    const std::string file = it->path().filename().string();
    const auto name = CheckpointName::Parse(file);
    if (!name || file != name->File() + ".log.csv") continue;
    auto& sum = train_sum[CostModel::Key(name->policy, name->preset)];
    // Rows "step,loss,lr,grad_norm,seconds"; `seconds` counts from the start of each (resumed)
    // run, so the rate is summed over the runs' own stretches.
    std::ifstream in(it->path());
    std::string line;
    std::getline(in, line);
    double last_step = 0, last_seconds = 0;
    while (std::getline(in, line)) {
      double step = 0, loss, lr, gn, seconds = 0;
      if (std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf,%lf", &step, &loss, &lr, &gn, &seconds) != 5)
        continue;
      if (seconds >= last_seconds && step > last_step) {
        sum.first += seconds - last_seconds;
        sum.second += step - last_step;
      }
      last_step = step;
      last_seconds = seconds;
    }
  }
  for (const auto& [k, v] : train_sum)
    if (v.second > 0) m.train_step[k] = v.first / v.second;
  return m;
}

std::string FormatDuration(double s) {
  char buf[32];
  if (s < 60)
    std::snprintf(buf, sizeof(buf), "%.0f s", s);
  else if (s < 3600)
    std::snprintf(buf, sizeof(buf), "%.1f min", s / 60);
  else
    std::snprintf(buf, sizeof(buf), "%.1f h", s / 3600);
  return buf;
}

struct PlannedCell {
  CellIdentity id;
  std::string record_path;
  size_t method = 0;
  bool done = false;
  bool orphan = false;  // a record whose checkpoint is not in the store
};

struct Training {
  std::string task, ckpt;
  size_t method;
  int64_t done_steps = 0, total_steps = 0;
};

// Control steps of one episode of `task` in this suite.
int EpisodeSteps(const Suite& suite, const std::string& task) {
  return suite.episode_steps > 0 ? suite.episode_steps
                                 : 2 * tasks::MakeTask(task)->max_episode_steps();
}

// Everything RunSuite decided before doing any work: paths, what is done, the missing jobs.
struct SuitePlan {
  std::string out, store, records_dir;
  EvalSettings settings;
  std::vector<std::string> demos_missing;
  std::vector<Training> trainings;
  std::vector<PlannedCell> cells;
  std::map<std::pair<std::string, size_t>, std::string> ckpt_of;
  std::vector<SuiteJob> jobs;  // the missing work in plan order (demos, then per pair)
  int todo = 0;                // missing cells
  double estimated_seconds = 0.0;
};

// The results folder and the store of a run: --out (default results/<suite>) and --store
// (default a "store" folder beside the results folder); InputError unless both can be written.
std::pair<std::string, std::string> SuiteFolders(const Suite& suite, const SuiteOptions& options) {
  const std::string out = options.out_dir.empty() ? "results/" + suite.name : options.out_dir;
  const std::string store =
      options.store_dir.empty()
          ? (fs::absolute(out).lexically_normal().parent_path() / "store").string()
          : options.store_dir;
  CheckOutputFolder(out, Msg("results folder '", out, "'"));
  CheckOutputFolder(store, Msg("store '", store, "'"));
  return {out, store};
}

// The locks a run holds on its results folder and its store, so that a second run on either
// stops at once (instead of training and evaluating the same things twice).
struct SuiteLocks {
  SuiteLocks(const Suite& suite, const SuiteOptions& options) {
    const auto [out, store] = SuiteFolders(suite, options);
    results = std::make_unique<FolderLock>(out, "results folder");
    if (fs::weakly_canonical(out) != fs::weakly_canonical(store))
      store_lock = std::make_unique<FolderLock>(store, "store");
  }
  std::unique_ptr<FolderLock> results, store_lock;
};

// A stored checkpoint must be what its name says: trained with the planned config (InputError
// naming the first differing key) and not beyond the planned iterations. Returns its step.
int64_t CheckedStoredSteps(const std::string& ckpt, const policy::PolicyConfig& want) {
  const policy::CheckpointMeta meta = policy::ReadCheckpointMeta(ckpt);
  const policy::PolicyConfig stored = AsPlanned(meta.config, want);
  if (policy::IdentityText(stored) != policy::IdentityText(want)) {
    policy::CheckConfigCompatible(stored, want, ckpt);  // names the key where it can
    throw InputError(Msg("checkpoint '", ckpt, "' was trained with another config than its name ",
                         "says (move it out of the store)"));
  }
  if (meta.step > want.train.iterations)
    throw InputError(Msg("checkpoint '", ckpt, "' is trained to step ", meta.step,
                         ", beyond the planned ", want.train.iterations, " iterations"));
  return meta.step;
}

// Checks every input and existing record, lists the missing jobs with their costs and (when
// `print`) prints the plan.
SuitePlan MakePlan(const Suite& suite, const SuiteOptions& options, bool print) {
  SuitePlan p;
  CheckThreads(options.threads, "--threads");
  std::tie(p.out, p.store) = SuiteFolders(suite, options);
  const std::string& out = p.out;
  const std::string& store = p.store;
  p.records_dir = (fs::path(out) / "records").string();
  p.settings = suite.Settings();
  p.settings.threads = options.threads;
  p.settings.egl_device = options.egl_device;
  const EvalSettings& base_settings = p.settings;
  const CostModel costs =
      MeasureCosts(fs::absolute(out).lexically_normal().parent_path().string(), store);

  // ---- Plan: what exists, what is missing; every existing record checked first. ----
  auto& trainings = p.trainings;
  auto& ckpt_of = p.ckpt_of;
  for (const auto& task : suite.tasks) {
    for (size_t mi = 0; mi < suite.methods.size(); ++mi) {
      const SuiteMethod& m = suite.methods[mi];
      if (!m.checkpoint.empty()) {  // evaluated as given: nothing to train
        ckpt_of[{task, mi}] = m.checkpoint;
        continue;
      }
      Training t{task, CheckpointPath(store, suite, m, task), mi};
      const policy::PolicyConfig want = MethodConfig(suite, m, task);
      t.total_steps = want.train.iterations;
      if (fs::exists(t.ckpt)) t.done_steps = CheckedStoredSteps(t.ckpt, want);
      ckpt_of[{task, mi}] = t.ckpt;
      if (t.done_steps < t.total_steps) trainings.push_back(t);
    }
  }
  auto& cells = p.cells;
  std::map<std::string, std::string> ckpt_hash;  // checkpoint -> content hash (finished ones)
  // What a record of this suite was evaluated with (its fingerprint covers both).
  const int want_batch = ResolvedBatch(suite.Settings());
  for (const auto& task : suite.tasks) {
    const int want_steps = EpisodeSteps(suite, task);
    for (size_t mi = 0; mi < suite.methods.size(); ++mi) {
      const SuiteMethod& m = suite.methods[mi];
      for (const auto& cond : suite.conditions) {
        for (int seed : suite.seeds) {
          PlannedCell c;
          c.method = mi;
          c.id = {suite.name,
                  task,
                  m.name,
                  m.policy,
                  m.preset,
                  cond,
                  static_cast<std::uint64_t>(seed),
                  m.label.empty() ? m.name : m.label,
                  m.paper,
                  suite.table,
                  m.figure_x,
                  static_cast<int>(mi)};
          c.record_path = (fs::path(p.records_dir) / RecordFileName(c.id)).string();
          if (fs::exists(c.record_path)) {
            const auto rec = ReadRecord(c.record_path);
            const std::string& ckpt = ckpt_of[{task, mi}];
            const bool trained = std::none_of(trainings.begin(), trainings.end(),
                                              [&](const Training& t) { return t.ckpt == ckpt; });
            const std::string where = Msg("record '", c.record_path, "'");
            std::string why;
            if (!fs::exists(ckpt)) {
              // A store without the checkpoint (a fresh clone: records are committed, the store
              // is not). The record stands if this suite's config and settings made it; whether
              // its pair still needs the training is decided below, once every cell is known.
              policy::PolicyConfig want = MethodConfig(suite, m, task);
              const auto made = policy::ReadStoredConfig(rec.at("policy_config").get<std::string>(),
                                                         Msg(where, ": policy_config"));
              if (want.action_dim == 0) want.action_dim = made.action_dim;
              if (want.state_dim == 0) want.state_dim = made.state_dim;
              const std::string fp =
                  RecordFingerprint(want, rec.at("checkpoint").at("hash").get<std::string>(),
                                    base_settings, want_steps, want_batch);
              if (fp != RecordFingerprint(rec, where))
                why = "it was made with another config or evaluation settings";
              else if (options.force)  // cannot be checked against its checkpoint: redone
                why = "its checkpoint is not in the store";
              c.orphan = true;
            } else if (!trained) {
              why = Msg("its checkpoint '", ckpt, "' is not trained yet");
            } else {
              if (!ckpt_hash.count(ckpt)) ckpt_hash[ckpt] = HashPolicyFile(ckpt);
              const auto meta = policy::ReadCheckpointMeta(ckpt);
              const std::string fp = RecordFingerprint(meta.config, ckpt_hash[ckpt], base_settings,
                                                       want_steps, want_batch);
              if (fp != RecordFingerprint(rec, where)) {
                why = rec["checkpoint"]["hash"] != ckpt_hash[ckpt]
                          ? Msg("it was made from another checkpoint (",
                                rec["checkpoint"]["hash"].get<std::string>(), ", now ",
                                ckpt_hash[ckpt], ")")
                          : std::string("it was made with another config or evaluation settings");
              }
            }
            if (why.empty()) {
              c.done = true;
            } else if (!options.force) {
              throw InputError(Msg(where, " does not match this suite: ", why,
                                   "; nothing was overwritten (pass --force to redo it)"));
            }
          }
          cells.push_back(c);
        }
      }
    }
  }
  // A pair whose checkpoint is not in the store: when every cell has its record, the records
  // stand and nothing is trained; otherwise it is trained and all its cells are redone, so that
  // every record of the pair comes from the checkpoint the store then holds.
  for (auto t = trainings.begin(); t != trainings.end();) {
    bool all = true, any = false;
    for (const auto& c : cells) {
      if (c.method != t->method || c.id.task != t->task) continue;
      all = all && c.orphan && c.done;
      any = any || c.orphan;
    }
    if (any && all) {
      spdlog::info(
          "{} {}: every cell has its record; its checkpoint '{}' is not in the store "
          "and is not trained",
          t->task, suite.methods[t->method].name, t->ckpt);
      t = trainings.erase(t);
      continue;
    }
    for (auto& c : cells) {
      if (c.method != t->method || c.id.task != t->task || !c.done) continue;
      spdlog::info("record '{}' is redone: its checkpoint is trained anew", c.record_path);
      c.done = false;
    }
    ++t;
  }
  // Demonstrations are made for the tasks that train.
  auto& demos_missing = p.demos_missing;
  for (const auto& task : suite.tasks) {
    const bool trains = std::any_of(trainings.begin(), trainings.end(),
                                    [&](const Training& t) { return t.task == task; });
    if (trains && DemosFile(DemosDir(store, task, suite.demos, suite.world_config)).empty())
      demos_missing.push_back(task);
  }

  // ---- The job graph, in the order one process runs it. ----
  std::map<std::string, int> demos_job;
  for (const auto& task : demos_missing) {
    SuiteJob j;
    j.kind = SuiteJob::Kind::kDemos;
    j.name = Msg("demos ", task);
    j.task = task;
    j.cost = suite.demos * 0.3;  // 50 PushCube demos with 128 px frames: 15 s, loaded
    demos_job[task] = static_cast<int>(p.jobs.size());
    p.jobs.push_back(j);
  }
  for (const auto& task : suite.tasks) {
    for (size_t mi = 0; mi < suite.methods.size(); ++mi) {
      const SuiteMethod& m = suite.methods[mi];
      int train_job = -1;
      for (size_t ti = 0; ti < trainings.size(); ++ti) {
        const Training& t = trainings[ti];
        if (t.task != task || t.method != mi) continue;
        SuiteJob j;
        j.kind = SuiteJob::Kind::kTrain;
        j.name = Msg("train ", task, " ", m.name);
        j.task = task;
        j.method = mi;
        j.index = ti;
        j.cost = (t.total_steps - t.done_steps) * costs.TrainStep(m.policy, m.preset);
        if (demos_job.count(task)) j.deps.push_back(demos_job[task]);
        train_job = static_cast<int>(p.jobs.size());
        p.jobs.push_back(j);
      }
      for (size_t ci = 0; ci < cells.size(); ++ci) {
        const PlannedCell& c = cells[ci];
        if (c.done || c.method != mi || c.id.task != task) continue;
        SuiteJob j;
        j.kind = SuiteJob::Kind::kCell;
        j.name = Msg("cell ", task, " ", m.name, " ", c.id.condition, " seed ", c.id.sampling_seed);
        j.task = task;
        j.method = mi;
        j.index = ci;
        j.cost = suite.episodes * EpisodeSteps(suite, task) * costs.EvalStep(m.policy, m.preset);
        if (train_job >= 0) j.deps.push_back(train_job);
        p.jobs.push_back(j);
        ++p.todo;
      }
    }
  }

  // ---- Estimate and print the plan. ----
  // Summed as demos, trainings, cells: the printed estimate does not depend on the job order.
  double est = 0.0, eval_est = 0.0;
  for (const auto kind : {SuiteJob::Kind::kDemos, SuiteJob::Kind::kTrain})
    for (const auto& j : p.jobs)
      if (j.kind == kind) est += j.cost;
  for (const auto& j : p.jobs)
    if (j.kind == SuiteJob::Kind::kCell) eval_est += j.cost;
  est += eval_est;
  p.estimated_seconds = est;
  if (!print) return p;
  std::printf("suite %s -> %s (store %s)\n", suite.name.c_str(), out.c_str(), store.c_str());
  for (const auto& j : p.jobs) {
    if (j.kind == SuiteJob::Kind::kDemos) {
      std::printf("  demos     %-15s %3d episodes                      ~%s\n", j.task.c_str(),
                  suite.demos, FormatDuration(j.cost).c_str());
    }
  }
  for (const auto& j : p.jobs) {
    if (j.kind != SuiteJob::Kind::kTrain) continue;
    const Training& t = trainings[j.index];
    const SuiteMethod& m = suite.methods[t.method];
    std::printf("  train     %-15s %-22s %6lld/%lld steps  ~%-9s %s\n", t.task.c_str(),
                (m.policy + "/" + m.preset).c_str(), static_cast<long long>(t.done_steps),
                static_cast<long long>(t.total_steps), FormatDuration(j.cost).c_str(),
                fs::path(t.ckpt).filename().c_str());
  }
  std::printf("  evaluate  %d of %zu cells (%d episodes each)         ~%s\n", p.todo, cells.size(),
              suite.episodes, FormatDuration(eval_est).c_str());
  std::printf("  estimated %s (per-step costs from %s)\n", FormatDuration(est).c_str(),
              costs.eval_step.empty() && costs.train_step.empty()
                  ? "built-in 2-core defaults"
                  : "earlier records/training logs, built-in defaults elsewhere");
  if (options.plan_only) {
    const SimulatedSchedule s = SimulateSchedule(p.jobs, options.plan_ranks);
    std::printf("  schedule  %zu jobs on %d rank%s: ~%s wall, %.1f%% idle\n", p.jobs.size(),
                s.ranks, s.ranks == 1 ? "" : "s", FormatDuration(s.wall_seconds).c_str(),
                100.0 * s.idle_share);
  }
  std::fflush(stdout);
  return p;
}

// Removes temporary records of a run killed mid-write and writes plan.json (once per run,
// before any job).
void PrepareOutputs(const Suite& suite, const SuitePlan& p) {
  // Temporary files of a run killed mid-write (records are renamed into place when complete),
  // in today's naming (common/files.h) and in the one of earlier builds ("<record>.tmp.<pid>").
  int removed = 0;
  for (const auto& c : p.cells) removed += RemoveStaleTemps(c.record_path);
  std::error_code ec;
  for (auto it = fs::directory_iterator(p.records_dir, ec); !ec && it != fs::directory_iterator();
       it.increment(ec)) {
    if (it->path().filename().string().find(".json.tmp.") != std::string::npos)
      removed += fs::remove(it->path(), ec);
  }
  if (removed > 0) spdlog::info("removed {} temporary file(s) of a killed run", removed);

  // The plan (every cell of the suite) lets tables mark the cells still missing.
  nlohmann::json plan = nlohmann::json::array();
  for (const auto& c : p.cells) plan.push_back(CellIdentityJson(c.id));
  WriteJsonAtomic((fs::path(p.out) / "plan.json").string(), {{"suite", suite.name},
                                                             {"table", suite.table},
                                                             {"title", suite.title},
                                                             {"tasks", suite.tasks},
                                                             {"conditions", suite.conditions},
                                                             {"cells", plan}});
}

// Tables and plots, once at the end.
void FinishOutputs(const std::string& out) {
  WriteTables(out);
  std::string why;
  if (GnuplotAvailable(&why)) {
    WritePlots(out);
  } else {
    spdlog::warn("plots skipped: {}", why);
  }
}

// Held while a record is written; a rank told to stop takes it for good before it exits, so a
// record is either complete or absent.
std::mutex& CommitMutex() {
  static std::mutex m;
  return m;
}

// Runs single jobs: the same functions, outputs and logs in one process and on every rank.
class JobRunner {
 public:
  // `rank` >= 0: this is rank `rank` of an MPI run (records note it in their provenance).
  JobRunner(const Suite& suite, const SuiteOptions& options, const SuitePlan& plan, int rank)
      : suite_(suite), options_(options), plan_(plan), rank_(rank) {}

  // Demonstrations, written to a temporary folder and renamed when complete.
  void RunDemos(const SuiteJob& job) {
    const std::string& task = job.task;
    if (!renderer_) {
      sim::RendererConfig rc;
      rc.device = options_.egl_device;
      renderer_ = sim::Renderer::Create(rc);
    }
    const std::string dir = DemosDir(plan_.store, task, suite_.demos, suite_.world_config);
    tasks::DemoConfig dc;
    dc.task = task;
    dc.episodes = suite_.demos;
    dc.world = suite_.world_config;
    dc.out_dir = dir + ".partial";
    dc.force = true;
    std::error_code ec;
    fs::remove_all(dc.out_dir, ec);
    ProgressBar bar("demos " + task, suite_.demos);
    const auto st = tasks::GenerateDemos(dc, renderer_.get(),
                                         [&](int kept, int /*tried*/) { bar.Update(kept); });
    bar.Finish(Msg(st.kept, "/", st.tried, " kept"));
    fs::rename(dc.out_dir, dir);
  }

  void ReleaseRenderer() { renderer_.reset(); }

  // Training, resuming from the last checkpoint.
  void RunTrain(const SuiteJob& job) {
    const Training& t = plan_.trainings[job.index];
    const SuiteMethod& m = suite_.methods[t.method];
    const std::string& task = t.task;
    const std::string& ckpt = t.ckpt;
    tasks::ReadOptions read;
    read.expect_task = task;
    tasks::Dataset data = tasks::ReadDataset(
        DemosFile(DemosDir(plan_.store, task, suite_.demos, suite_.world_config)), read);
    const policy::PolicyConfig config = MethodConfig(suite_, m, task);
    // Ground-truth flow is not in the file: replay the episodes through the renderer.
    if (config.HasTemporalStream() && config.optical_flow.ground_truth())
      AttachGroundTruthFlow(&data, options_.egl_device);
    policy::TrainOptions to;
    to.out_path = ckpt;
    to.resume = t.done_steps > 0;
    to.progress = options_.progress;
    fs::create_directories(fs::path(ckpt).parent_path());
    spdlog::info("train {} {}/{} -> {}{}", task, m.policy, m.preset, ckpt,
                 to.resume ? Msg(" (resuming at step ", t.done_steps, ")") : "");
    const auto ts = policy::Train(config, data, to);
    spdlog::info("train {} {}: loss {:.3f} -> {:.3f} in {:.0f} s", task, m.name, ts.first_loss,
                 ts.last_loss, ts.seconds);
  }

  // Loads the trained policy of (task, method) unless it is the one loaded last.
  void EnsurePolicy(const SuiteJob& job) {
    const std::string& ckpt = plan_.ckpt_of.at({job.task, job.method});
    if (policy_ && ckpt == policy_ckpt_) return;
    policy_.reset();
    policy_ = policy::LoadPolicy(ckpt, at::Device(plan_.settings.device));
    const policy::CheckpointMeta meta = policy::ReadCheckpointMeta(ckpt);
    config_yaml_ = ToYamlText(meta.config);
    // Records name the checkpoint relative to the store: the same on every machine.
    ckpt_ref_ = {fs::path(ckpt).lexically_relative(plan_.store).string(), HashPolicyFile(ckpt),
                 meta.step};
    if (ckpt_ref_.path.empty() || ckpt_ref_.path.rfind("..", 0) == 0) ckpt_ref_.path = ckpt;
    policy_ckpt_ = ckpt;
  }

  // One evaluation cell and its record.
  CellResult RunCellJob(const SuiteJob& job, const CellProgress& progress) {
    EnsurePolicy(job);
    const PlannedCell& c = plan_.cells[job.index];
    VideoOptions video;
    if (!suite_.video_episodes.empty()) {
      const std::string file = RecordFileName(c.id);
      video.dir = (fs::path(plan_.out) / "videos").string();
      video.episodes = suite_.video_episodes;
      video.prefix = file.substr(0, file.size() - 5);
    }
    const CellSpec spec{c.id.task, c.id.condition, c.id.sampling_seed};
    const CellResult r = RunCell(*policy_, spec, plan_.settings, video, progress);
    nlohmann::json rec = MakeRecord(c.id, config_yaml_, ckpt_ref_, plan_.settings, r);
    if (rank_ >= 0) rec["provenance"]["rank"] = rank_;
    {
      std::lock_guard<std::mutex> lock(CommitMutex());
      WriteJsonAtomic(c.record_path, rec);
    }
    spdlog::info("cell {} {} {} seed {}: success {}/{} ({:.0f} s)", c.id.task, c.id.method,
                 c.id.condition, c.id.sampling_seed, r.successes(), suite_.episodes,
                 r.wall_seconds);
    return r;
  }

  // Any job, without progress bars (the MPI ranks).
  void Run(const SuiteJob& job) {
    switch (job.kind) {
      case SuiteJob::Kind::kDemos:
        RunDemos(job);
        break;
      case SuiteJob::Kind::kTrain:
        ReleaseRenderer();
        RunTrain(job);
        break;
      case SuiteJob::Kind::kCell:
        ReleaseRenderer();
        RunCellJob(job, nullptr);
        break;
    }
  }

 private:
  const Suite& suite_;
  const SuiteOptions& options_;
  const SuitePlan& plan_;
  const int rank_;
  std::unique_ptr<sim::Renderer> renderer_;
  std::unique_ptr<policy::Policy> policy_;
  std::string policy_ckpt_, config_yaml_;
  CheckpointRef ckpt_ref_;
};

// One process: the jobs in plan order, one progress bar per (task, method), tables rewritten
// after each pair's cells so a long suite's tables fill in as it goes.
void RunSequential(const Suite& suite, const SuiteOptions& options, const SuitePlan& p,
                   SuiteSummary* summary) {
  JobRunner runner(suite, options, p, -1);
  const auto& jobs = p.jobs;
  int cells_done = 0;
  std::unique_ptr<ProgressBar> bar;
  long steps_before = 0;
  int successes = 0, episodes_done = 0;
  for (size_t ji = 0; ji < jobs.size(); ++ji) {
    const SuiteJob& job = jobs[ji];
    if (job.kind == SuiteJob::Kind::kDemos) {
      runner.RunDemos(job);
      ++summary->demos_made;
      continue;
    }
    runner.ReleaseRenderer();
    if (job.kind == SuiteJob::Kind::kTrain) {
      runner.RunTrain(job);
      ++summary->trainings_run;
      continue;
    }
    auto same_pair = [&](size_t k) {
      return k < jobs.size() && jobs[k].kind == SuiteJob::Kind::kCell && jobs[k].task == job.task &&
             jobs[k].method == job.method;
    };
    if (!bar) {
      runner.EnsurePolicy(job);
      long pair_steps = 0;
      for (size_t k = ji; same_pair(k); ++k)
        pair_steps += static_cast<long>(suite.episodes) * EpisodeSteps(suite, job.task);
      bar =
          std::make_unique<ProgressBar>(Msg("eval ", job.task, " ", suite.methods[job.method].name),
                                        std::max<long>(1, pair_steps));
      steps_before = 0;
      successes = 0;
      episodes_done = 0;
    }
    const CellResult r = runner.RunCellJob(job, [&](long done, long, int succ) {
      bar->Update(steps_before + done,
                  Msg("cells ", cells_done, "/", p.todo, ", success ", successes + succ, "/",
                      episodes_done + (done > 0 ? suite.episodes : 0)));
    });
    steps_before += static_cast<long>(suite.episodes) * r.episode_steps;
    successes += r.successes();
    episodes_done += suite.episodes;
    ++cells_done;
    ++summary->cells_run;
    if (!same_pair(ji + 1)) {
      bar->Finish(
          Msg("cells ", cells_done, "/", p.todo, ", success ", successes, "/", episodes_done));
      bar.reset();
      WriteTables(p.out);
    }
  }
}

// The exit code main() gives an exception (bench/cli/main.cc).
// A persistent thread that runs the jobs handed to this rank, so the MPI thread stays free to
// poll (rank 0 schedules and works at once).
class LocalWorker {
 public:
  LocalWorker(JobRunner* runner, const std::vector<SuiteJob>* jobs)
      : runner_(runner), jobs_(jobs), thread_([this] { Loop(); }) {}
  ~LocalWorker() {
    {
      std::lock_guard<std::mutex> l(mu_);
      quit_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  void Submit(int job) {
    {
      std::lock_guard<std::mutex> l(mu_);
      MTP_CHECK(pending_ < 0 && running_ < 0 && !has_result_);
      pending_ = job;
    }
    cv_.notify_all();
  }
  // True once the submitted job has ended, with its index, exit code (0 = ok) and error.
  bool TakeResult(int* job, int* code, std::string* error) {
    std::lock_guard<std::mutex> l(mu_);
    if (!has_result_) return false;
    has_result_ = false;
    *job = result_job_;
    *code = result_code_;
    *error = result_error_;
    return true;
  }

 private:
  void Loop() {
    std::unique_lock<std::mutex> l(mu_);
    while (true) {
      cv_.wait(l, [this] { return quit_ || pending_ >= 0; });
      if (quit_) return;
      running_ = pending_;
      pending_ = -1;
      l.unlock();
      int code = 0;
      std::string error;
      try {
        runner_->Run((*jobs_)[running_]);
      } catch (const std::exception& e) {
        code = ExitCodeOf(e);
        error = e.what();
      }
      l.lock();
      result_job_ = running_;
      result_code_ = code;
      result_error_ = error;
      has_result_ = true;
      running_ = -1;
    }
  }

  JobRunner* runner_;
  const std::vector<SuiteJob>* jobs_;
  std::mutex mu_;
  std::condition_variable cv_;
  int pending_ = -1, running_ = -1;
  bool quit_ = false, has_result_ = false;
  int result_job_ = -1, result_code_ = 0;
  std::string result_error_;
  std::thread thread_;  // last: starts after the members it reads
};

constexpr auto kPollSleep = std::chrono::milliseconds(2);

// Every rank: stops at once with `code`, holding the commit lock so no record is half-written.
[[noreturn]] void StopRank(MpiSession* mpi, int code) {
  CommitMutex().lock();
  std::fflush(nullptr);
  mpi->Finalize();
  std::_Exit(code);
}

// Rank 0 of an MPI run: hands the first ready job to each free rank (itself included, on its
// worker thread), rewrites tables when a pair's cells are all done, stops everyone on a failure.
void RunScheduler(const SuitePlan& p, MpiSession* mpi, LocalWorker* worker, SuiteSummary* summary) {
  const auto& jobs = p.jobs;
  const size_t n = jobs.size();
  std::vector<bool> started(n, false), done(n, false);
  std::vector<int> running(mpi->size(), -1);
  std::map<std::pair<std::string, size_t>, int> cells_left;
  for (const auto& j : jobs)
    if (j.kind == SuiteJob::Kind::kCell) ++cells_left[{j.task, j.method}];
  LocalWorker& local = *worker;
  size_t finished = 0;
  auto handle = [&](int rank, int job, int code, const std::string& error) {
    MTP_CHECK(job >= 0 && static_cast<size_t>(job) < n && running[rank] == job);
    if (code != 0) {
      for (int r = 1; r < mpi->size(); ++r) mpi->Send(r, kTagStop, code);
      std::fprintf(stderr, "error: job '%s' failed on rank %d: %s\n", jobs[job].name.c_str(), rank,
                   error.c_str());
      StopRank(mpi, code);
    }
    running[rank] = -1;
    done[job] = true;
    ++finished;
    const SuiteJob& j = jobs[job];
    switch (j.kind) {
      case SuiteJob::Kind::kDemos:
        ++summary->demos_made;
        break;
      case SuiteJob::Kind::kTrain:
        ++summary->trainings_run;
        break;
      case SuiteJob::Kind::kCell:
        ++summary->cells_run;
        if (--cells_left[{j.task, j.method}] == 0) WriteTables(p.out);
        break;
    }
  };
  while (finished < n) {
    for (int r = 0; r < mpi->size(); ++r) {
      if (running[r] >= 0) continue;
      const int j = FirstReadyJob(jobs, started, done);
      if (j < 0) break;
      started[j] = true;
      running[r] = j;
      if (r == 0) {
        local.Submit(j);
      } else {
        mpi->Send(r, kTagJob, j);
      }
    }
    bool any = false;
    int job = 0, code = 0;
    std::string error;
    if (local.TakeResult(&job, &code, &error)) {
      any = true;
      handle(0, job, code, error);
    }
    MpiMessage m;
    while (mpi->Poll(&m)) {
      any = true;
      if (m.tag == kTagDone) {
        handle(m.source, m.value, 0, "");
      } else if (m.tag == kTagFail) {
        const auto cut = m.text.find(' ');
        handle(m.source, m.value, std::atoi(m.text.substr(0, cut).c_str()),
               cut == std::string::npos ? "" : m.text.substr(cut + 1));
      }
    }
    if (!any) std::this_thread::sleep_for(kPollSleep);
  }
}

// Ranks 1..N-1: run the jobs rank 0 sends, report each, until told to stop.
void RunWorkerRank(MpiSession* mpi, LocalWorker* worker) {
  LocalWorker& local = *worker;
  while (true) {
    bool any = false;
    int job = 0, code = 0;
    std::string error;
    if (local.TakeResult(&job, &code, &error)) {
      any = true;
      if (code == 0) {
        mpi->Send(0, kTagDone, job);
      } else {
        mpi->Send(0, kTagFail, job, Msg(code, " ", error));
      }
    }
    MpiMessage m;
    if (mpi->Poll(&m)) {
      any = true;
      if (m.tag == kTagJob) local.Submit(m.value);
      if (m.tag == kTagStop) {
        if (m.value != 0) StopRank(mpi, m.value);
        return;
      }
    }
    if (!any) std::this_thread::sleep_for(kPollSleep);
  }
}

// An MPI run with more than one rank: every rank plans (the same files give the same plan),
// rank 0 prints it and prepares the outputs, then rank 0 schedules the jobs.
void RunParallel(const Suite& suite, SuiteOptions options, MpiSession* mpi, SuiteSummary* summary) {
  const int rank = mpi->rank();
  spdlog::set_pattern(Msg("[%H:%M:%S] [%^%l%$] [rank ", rank, "] %v"));
  options.progress = false;  // N bars on one terminal are unreadable; the log lines remain
  SuitePlan p;
  int code = 0;
  std::string error;
  std::unique_ptr<SuiteLocks> locks;  // rank 0 holds them for the whole run
  try {
    if (rank == 0) locks = std::make_unique<SuiteLocks>(suite, options);
    p = MakePlan(suite, options, rank == 0);
    if (rank == 0) PrepareOutputs(suite, p);
  } catch (const std::exception& e) {
    code = ExitCodeOf(e);
    error = e.what();
  }
  // Nobody starts before rank 0 has checked and prepared everything; if any rank failed, all stop.
  code = mpi->AllMax(code);
  if (code != 0) {
    if (rank == 0)
      std::fprintf(stderr, "error: %s\n",
                   error.empty() ? "planning failed on another rank" : error.c_str());
    StopRank(mpi, code);
  }
  summary->out_dir = p.out;
  summary->estimated_seconds = p.estimated_seconds;
  summary->cells_skipped = static_cast<int>(p.cells.size()) - p.todo;
  JobRunner runner(suite, options, p, rank);
  LocalWorker local(&runner, &p.jobs);  // outlives the handler below, which never returns
  if (rank == 0) {
    try {
      RunScheduler(p, mpi, &local, summary);
      FinishOutputs(p.out);
    } catch (const std::exception& e) {
      // Rank 0's own failure (tables, plots): the others would wait for jobs forever.
      const int c = ExitCodeOf(e);
      for (int r = 1; r < mpi->size(); ++r) mpi->Send(r, kTagStop, c);
      std::fprintf(stderr, "error: %s\n", e.what());
      StopRank(mpi, c);
    }
    // The others wait (polling, asleep) until the tables and plots are written, not in a spinning
    // MPI_Finalize.
    for (int r = 1; r < mpi->size(); ++r) mpi->Send(r, kTagStop, 0);
  } else {
    summary->root = false;
    RunWorkerRank(mpi, &local);
  }
}

}  // namespace

SuiteSummary RunSuite(const Suite& suite, const SuiteOptions& options) {
  const auto t0 = Clock::now();
  SuiteSummary summary;
  std::unique_ptr<MpiSession> mpi;
  if (LaunchedUnderMpi()) mpi = std::make_unique<MpiSession>();
  if (mpi && mpi->size() > 1 && options.plan_only && mpi->rank() != 0) {
    summary.root = false;  // the plan is printed once, by rank 0
    return summary;
  }
  if (mpi && mpi->size() > 1 && !options.plan_only) {
    RunParallel(suite, options, mpi.get(), &summary);
  } else {
    std::unique_ptr<SuiteLocks> locks;
    if (!options.plan_only) locks = std::make_unique<SuiteLocks>(suite, options);
    const SuitePlan p = MakePlan(suite, options, true);
    summary.out_dir = p.out;
    summary.estimated_seconds = p.estimated_seconds;
    summary.cells_skipped = static_cast<int>(p.cells.size()) - p.todo;
    if (options.plan_only) return summary;
    PrepareOutputs(suite, p);
    RunSequential(suite, options, p, &summary);
    FinishOutputs(p.out);
  }
  summary.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return summary;
}

}  // namespace mtp::eval
