// Suites: the suite file's schema and validation, and the store paths of demonstrations and
// checkpoints (the rest of RunSuite: bench/eval/suite_plan.h).
#include "bench/eval/suite.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "bench/eval/record.h"
#include "bench/eval/store_names.h"
#include "bench/eval/suite_plan.h"
#include "common/config.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "policy/checkpoint.h"
#include "policy/config.h"
#include "policy/registry.h"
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
  f->Add("differences", &differences);
  f->Add("reuse", &reuse);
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

}  // namespace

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

namespace {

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
    if (m.checkpoint.empty() && !policy::FindPolicy(m.policy).family->trainable)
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
  for (size_t i = 0; i < s->differences.size(); ++i) {
    const auto& d = s->differences[i];
    if (d.size() != 2 || d[0] == d[1])
      throw InputError(Msg("differences[", i, "]: expected [a, b], two different method names ",
                           "(a's success minus b's)"));
    for (const auto& n : d)
      if (!names.count(n))
        throw InputError(
            UnknownName("method", n, {names.begin(), names.end()}, Msg("differences[", i, "]")));
  }
  for (size_t i = 0; i < s->reuse.size(); ++i)
    if (s->reuse[i].empty())
      throw InputError(Msg("reuse[", i, "]: empty (another suite's results folder or name)"));
  RejectRepeats("reuse", s->reuse);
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

// A stored config as the planned one is compared with: training fills the dimensions in from
// the data, so a planned 0 ("from the data") matches any stored value.
policy::PolicyConfig AsPlanned(policy::PolicyConfig stored, const policy::PolicyConfig& planned) {
  if (planned.action_dim == 0) stored.action_dim = 0;
  if (planned.state_dim == 0) stored.state_dim = 0;
  return stored;
}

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

}  // namespace mtp::eval
