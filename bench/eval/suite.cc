#include "bench/eval/suite.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "bench/eval/gt_flow.h"
#include "bench/eval/plot.h"
#include "bench/eval/record.h"
#include "bench/eval/tables.h"
#include "common/config.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "common/progress.h"
#include "policy/checkpoint.h"
#include "policy/config.h"
#include "policy/policy.h"
#include "policy/registry.h"
#include "policy/trainer.h"
#include "sim/render/renderer.h"
#include "tasks/dataset.h"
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
  f->Add("demos", &demos);
  f->Add("train_seed", &train_seed);
  f->Add("iterations", &iterations);
  f->Add("video_episodes", &video_episodes);
}

EvalSettings Suite::Settings() const {
  EvalSettings s;
  s.episodes = episodes;
  s.episode_steps = episode_steps;
  s.batch = batch;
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
  return c;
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
      throw InputError(Msg("tasks[", i, "]: unknown task '", s->tasks[i],
                           "' (known: ", JoinNames(task_names), ")"));
  if (s->methods.empty()) throw InputError("methods: the list is empty");
  const auto policies = policy::PolicyNames();
  const auto presets = policy::PresetNames();
  std::set<std::string> names;
  for (size_t i = 0; i < s->methods.size(); ++i) {
    SuiteMethod& m = s->methods[i];
    if (m.policy.empty()) throw InputError(Msg("methods[", i, "].policy: missing"));
    if (!Contains(policies, m.policy))
      throw InputError(Msg("methods[", i, "].policy: unknown policy '", m.policy,
                           "' (known: ", JoinNames(policies), ")"));
    if (!Contains(presets, m.preset))
      throw InputError(Msg("methods[", i, "].preset: unknown preset '", m.preset,
                           "' (known: ", JoinNames(presets), ")"));
    if (m.name.empty()) m.name = m.policy;
    if (!names.insert(m.name).second)
      throw InputError(Msg("methods[", i, "].name: '", m.name, "' is used twice"));
    try {
      MethodConfig(*s, m, s->tasks[0]);
    } catch (const InputError& e) {
      throw InputError(Msg("methods[", i, "] (", m.name, "): ", e.what()));
    }
  }
  if (s->conditions.empty()) throw InputError("conditions: the list is empty");
  const auto conds = tasks::ConditionNames();
  for (size_t i = 0; i < s->conditions.size(); ++i)
    if (!Contains(conds, s->conditions[i]))
      throw InputError(Msg("conditions[", i, "]: unknown condition '", s->conditions[i],
                           "' (known: ", JoinNames(conds), ")"));
  if (s->seeds.empty()) throw InputError("seeds: the list is empty");
  for (size_t i = 0; i < s->seeds.size(); ++i)
    if (s->seeds[i] < 0) throw InputError(Msg("seeds[", i, "]: must be >= 0, got ", s->seeds[i]));
  if (s->demos < 1) throw InputError(Msg("demos: must be >= 1, got ", s->demos));
  if (s->iterations < 0) throw InputError(Msg("iterations: must be >= 0, got ", s->iterations));
  if (s->train_seed < 0) throw InputError(Msg("train_seed: must be >= 0, got ", s->train_seed));
  s->Settings().Validate();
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
  try {
    ValidateSuite(&s);
  } catch (const InputError& e) {
    throw InputError(Msg(what, ": ", e.what()));
  }
  s.source = path;
  return s;
}

std::string DemosDir(const std::string& store_dir, const std::string& task, int demos) {
  return (fs::path(store_dir) / "demos" / Msg(task, "_n", demos)).string();
}

std::string CheckpointPath(const std::string& store_dir, const Suite& suite,
                           const SuiteMethod& method, const std::string& task) {
  const std::string hash = HashText(ToYamlText(MethodConfig(suite, method, task))).substr(0, 10);
  return (fs::path(store_dir) / "checkpoints" / task /
          Msg(method.policy, "_", method.preset, "_", hash, "_d", suite.demos, "_s",
              suite.train_seed, ".ckpt"))
      .string();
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
  std::map<std::string, double> eval_step;   // policy/preset -> s per episode-step of a cell
  std::map<std::string, double> train_step;  // policy_preset -> s per training step
  double EvalStep(const std::string& policy, const std::string& preset) const {
    auto it = eval_step.find(policy + "/" + preset);
    if (it != eval_step.end()) return it->second;
    // 2-core defaults: batch-50 cells, FP/MTP 10 Euler steps, DP 100 DDPM steps.
    const bool cpu = preset != "quick";
    const bool ddpm = policy.rfind("dp", 0) == 0;
    return (cpu ? 0.004 : 0.002) * (ddpm ? 6.0 : 1.0) + 0.0012;
  }
  double TrainStep(const std::string& policy, const std::string& preset) const {
    auto it = train_step.find(policy + "_" + preset);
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
      const std::string key =
          j["cell"]["policy"].get<std::string>() + "/" + j["cell"]["preset"].get<std::string>();
      auto& s = eval_sum[key];
      s.first += j["provenance"]["wall_seconds"].get<double>();
      s.second +=
          j["settings"]["episodes"].get<double>() * j["settings"]["episode_steps"].get<double>();
    } catch (const std::exception&) {
    }
  }
  for (const auto& [k, v] : eval_sum)
    if (v.second > 0) m.eval_step[k] = v.first / v.second;
  for (auto it = fs::recursive_directory_iterator(fs::path(store_dir) / "checkpoints", ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    const std::string n = it->path().filename().string();
    if (n.size() < 13 || n.substr(n.size() - 13) != ".ckpt.log.csv") continue;
    std::ifstream in(it->path());
    std::string line, last;
    std::getline(in, line);
    while (std::getline(in, line))
      if (!line.empty()) last = line;
    double step = 0, loss, lr, gn, seconds = 0;
    if (std::sscanf(last.c_str(), "%lf,%lf,%lf,%lf,%lf", &step, &loss, &lr, &gn, &seconds) == 5 &&
        step > 0) {
      // file name: <policy>_<preset>_<hash>_d<demos>_s<seed>.ckpt.log.csv
      const auto parts = n.substr(0, n.find("_d"));
      const auto cut = parts.rfind('_');
      if (cut != std::string::npos) m.train_step[parts.substr(0, cut)] = seconds / step;
    }
  }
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
};

}  // namespace

namespace {
// Control steps of one episode of `task` in this suite.
int EpisodeSteps(const Suite& suite, const std::string& task) {
  return suite.episode_steps > 0 ? suite.episode_steps
                                 : 2 * tasks::MakeTask(task)->max_episode_steps();
}
}  // namespace

SuiteSummary RunSuite(const Suite& suite, const SuiteOptions& options) {
  const auto t0 = Clock::now();
  SuiteSummary summary;
  const std::string out = options.out_dir.empty() ? "results/" + suite.name : options.out_dir;
  const std::string store =
      options.store_dir.empty()
          ? (fs::absolute(out).lexically_normal().parent_path() / "store").string()
          : options.store_dir;
  summary.out_dir = out;
  const std::string records_dir = (fs::path(out) / "records").string();
  const EvalSettings base_settings = [&] {
    EvalSettings s = suite.Settings();
    s.threads = options.threads;
    s.egl_device = options.egl_device;
    return s;
  }();
  const CostModel costs =
      MeasureCosts(fs::absolute(out).lexically_normal().parent_path().string(), store);

  // ---- Plan: what exists, what is missing; every existing record checked first. ----
  struct Training {
    std::string task, ckpt;
    size_t method;
    int64_t done_steps = 0, total_steps = 0;
  };
  std::vector<std::string> demos_missing;
  for (const auto& task : suite.tasks)
    if (DemosFile(DemosDir(store, task, suite.demos)).empty()) demos_missing.push_back(task);
  std::vector<Training> trainings;
  std::map<std::pair<std::string, size_t>, std::string> ckpt_of;
  for (const auto& task : suite.tasks) {
    for (size_t mi = 0; mi < suite.methods.size(); ++mi) {
      const SuiteMethod& m = suite.methods[mi];
      Training t{task, CheckpointPath(store, suite, m, task), mi};
      t.total_steps = MethodConfig(suite, m, task).train.iterations;
      if (fs::exists(t.ckpt)) t.done_steps = policy::ReadCheckpointMeta(t.ckpt).step;
      ckpt_of[{task, mi}] = t.ckpt;
      if (t.done_steps < t.total_steps) trainings.push_back(t);
    }
  }
  std::vector<PlannedCell> cells;
  std::map<std::string, std::string> ckpt_hash;  // checkpoint -> content hash (finished ones)
  for (const auto& task : suite.tasks) {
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
          c.record_path = (fs::path(records_dir) / RecordFileName(c.id)).string();
          if (fs::exists(c.record_path)) {
            const auto rec = ReadRecord(c.record_path);
            const std::string& ckpt = ckpt_of[{task, mi}];
            const bool trained = std::none_of(trainings.begin(), trainings.end(),
                                              [&](const Training& t) { return t.ckpt == ckpt; });
            std::string why;
            if (!trained) {
              why = Msg("its checkpoint '", ckpt, "' is not trained yet");
            } else {
              if (!ckpt_hash.count(ckpt)) ckpt_hash[ckpt] = HashFile(ckpt);
              const auto meta = policy::ReadCheckpointMeta(ckpt);
              EvalSettings s = base_settings;
              const int want_steps = EpisodeSteps(suite, task);
              const int want_batch =
                  suite.batch > 0 ? std::min(suite.batch, suite.episodes) : suite.episodes;
              const std::string fp = RecordFingerprint(ToYamlText(meta.config), ckpt_hash[ckpt], s,
                                                       want_steps, want_batch);
              if (fp != rec["fingerprint"].get<std::string>()) {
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
              throw InputError(Msg("record '", c.record_path, "' does not match this suite: ", why,
                                   "; nothing was overwritten (pass --force to redo it)"));
            }
          }
          cells.push_back(c);
        }
      }
    }
  }

  // ---- Estimate and print the plan. ----
  double est = 0.0;
  std::printf("suite %s -> %s (store %s)\n", suite.name.c_str(), out.c_str(), store.c_str());
  for (const auto& task : demos_missing) {
    const double s = suite.demos * 0.3;  // 50 PushCube demos with 128 px frames: 15 s, loaded
    est += s;
    std::printf("  demos     %-15s %3d episodes                      ~%s\n", task.c_str(),
                suite.demos, FormatDuration(s).c_str());
  }
  for (const auto& t : trainings) {
    const SuiteMethod& m = suite.methods[t.method];
    const double s = (t.total_steps - t.done_steps) * costs.TrainStep(m.policy, m.preset);
    est += s;
    std::printf("  train     %-15s %-22s %6lld/%lld steps  ~%s\n", t.task.c_str(),
                (m.policy + "/" + m.preset).c_str(), static_cast<long long>(t.done_steps),
                static_cast<long long>(t.total_steps), FormatDuration(s).c_str());
  }
  int todo = 0;
  double eval_est = 0.0;
  for (const auto& c : cells) {
    if (c.done) continue;
    ++todo;
    const SuiteMethod& m = suite.methods[c.method];
    const int steps = EpisodeSteps(suite, c.id.task);
    eval_est += suite.episodes * steps * costs.EvalStep(m.policy, m.preset);
  }
  est += eval_est;
  std::printf("  evaluate  %d of %zu cells (%d episodes each)         ~%s\n", todo, cells.size(),
              suite.episodes, FormatDuration(eval_est).c_str());
  std::printf("  estimated %s (per-step costs from %s)\n", FormatDuration(est).c_str(),
              costs.eval_step.empty() && costs.train_step.empty()
                  ? "built-in 2-core defaults"
                  : "earlier records/training logs, built-in defaults elsewhere");
  std::fflush(stdout);
  summary.estimated_seconds = est;
  summary.cells_skipped = static_cast<int>(cells.size()) - todo;
  if (options.plan_only) return summary;

  // Temporary files of a run killed mid-write (records are renamed into place when complete).
  std::error_code ec;
  for (auto it = fs::directory_iterator(records_dir, ec); !ec && it != fs::directory_iterator();
       it.increment(ec)) {
    if (it->path().filename().string().find(".json.tmp.") != std::string::npos)
      fs::remove(it->path(), ec);
  }

  // The plan (every cell of the suite) lets tables mark the cells still missing.
  nlohmann::json plan = nlohmann::json::array();
  for (const auto& c : cells) plan.push_back(CellIdentityJson(c.id));
  WriteJsonAtomic((fs::path(out) / "plan.json").string(), {{"suite", suite.name},
                                                           {"table", suite.table},
                                                           {"title", suite.title},
                                                           {"tasks", suite.tasks},
                                                           {"conditions", suite.conditions},
                                                           {"cells", plan}});

  // ---- Demonstrations (written to a temporary folder, renamed when complete). ----
  std::unique_ptr<sim::Renderer> renderer;
  for (const auto& task : demos_missing) {
    if (!renderer) {
      sim::RendererConfig rc;
      rc.device = options.egl_device;
      renderer = sim::Renderer::Create(rc);
    }
    const std::string dir = DemosDir(store, task, suite.demos);
    tasks::DemoConfig dc;
    dc.task = task;
    dc.episodes = suite.demos;
    dc.out_dir = dir + ".partial";
    dc.force = true;
    fs::remove_all(dc.out_dir, ec);
    ProgressBar bar("demos " + task, suite.demos);
    const auto st =
        tasks::GenerateDemos(dc, renderer.get(), [&](int kept, int tried) { bar.Update(kept); });
    bar.Finish(Msg(st.kept, "/", st.tried, " kept"));
    fs::rename(dc.out_dir, dir);
    ++summary.demos_made;
  }
  renderer.reset();

  // ---- Per (task, method): training (resumes from the last checkpoint), then its cells. The
  // records of a pair land as soon as it is evaluated, so a long suite's tables fill in as it
  // goes (they are rewritten after every pair).
  const EvalSettings settings = base_settings;
  int cells_done = 0;
  for (const auto& task : suite.tasks) {
    for (size_t mi = 0; mi < suite.methods.size(); ++mi) {
      const SuiteMethod& m = suite.methods[mi];
      const std::string& ckpt = ckpt_of[{task, mi}];
      const auto t = std::find_if(trainings.begin(), trainings.end(),
                                  [&](const Training& x) { return x.ckpt == ckpt; });
      if (t != trainings.end()) {
        tasks::ReadOptions read;
        read.expect_task = task;
        tasks::Dataset data =
            tasks::ReadDataset(DemosFile(DemosDir(store, task, suite.demos)), read);
        const policy::PolicyConfig config = MethodConfig(suite, m, task);
        if (config.HasTemporalStream() && config.optical_flow.ground_truth())
          AttachGroundTruthFlow(&data, options.egl_device);
        policy::TrainOptions to;
        to.out_path = ckpt;
        to.resume = t->done_steps > 0;
        to.progress = options.progress;
        fs::create_directories(fs::path(ckpt).parent_path());
        spdlog::info("train {} {}/{} -> {}{}", task, m.policy, m.preset, ckpt,
                     to.resume ? Msg(" (resuming at step ", t->done_steps, ")") : "");
        const auto ts = policy::Train(config, data, to);
        spdlog::info("train {} {}: loss {:.3f} -> {:.3f} in {:.0f} s", task, m.name,
                     ts.first_loss, ts.last_loss, ts.seconds);
        ++summary.trainings_run;
      }
      std::vector<const PlannedCell*> pair_cells;
      long pair_steps = 0;
      for (const auto& c : cells) {
        if (c.done || c.method != mi || c.id.task != task) continue;
        pair_cells.push_back(&c);
        pair_steps += static_cast<long>(suite.episodes) * EpisodeSteps(suite, task);
      }
      if (pair_cells.empty()) continue;
      const auto pol = policy::LoadPolicy(ckpt, at::Device(settings.device));
      const std::string config_yaml = ToYamlText(policy::ReadCheckpointMeta(ckpt).config);
      const std::string hash = HashFile(ckpt);
      ProgressBar bar(Msg("eval ", task, " ", m.name), std::max<long>(1, pair_steps));
      long steps_before = 0;
      int successes = 0, episodes_done = 0;
      for (const PlannedCell* c : pair_cells) {
        VideoOptions video;
        if (!suite.video_episodes.empty()) {
          const std::string file = RecordFileName(c->id);
          video.dir = (fs::path(out) / "videos").string();
          video.episodes = suite.video_episodes;
          video.prefix = file.substr(0, file.size() - 5);
        }
        const CellSpec spec{c->id.task, c->id.condition, c->id.sampling_seed};
        const CellResult r = RunCell(*pol, spec, settings, video, [&](long done, long, int succ) {
          bar.Update(steps_before + done,
                     Msg("cells ", cells_done, "/", todo, ", success ", successes + succ, "/",
                         episodes_done + (done > 0 ? suite.episodes : 0)));
        });
        steps_before += static_cast<long>(suite.episodes) * r.episode_steps;
        successes += r.successes();
        episodes_done += suite.episodes;
        ++cells_done;
        WriteJsonAtomic(c->record_path, MakeRecord(c->id, config_yaml, ckpt, hash, settings, r));
        spdlog::info("cell {} {} {} seed {}: success {}/{} ({:.0f} s)", c->id.task, c->id.method,
                     c->id.condition, c->id.sampling_seed, r.successes(), suite.episodes,
                     r.wall_seconds);
        ++summary.cells_run;
      }
      bar.Finish(Msg("cells ", cells_done, "/", todo, ", success ", successes, "/", episodes_done));
      WriteTables(out);
    }
  }

  // ---- Tables and plots. ----
  WriteTables(out);
  std::string why;
  if (GnuplotAvailable(&why)) {
    WritePlots(out);
  } else {
    spdlog::warn("plots skipped: {}", why);
  }
  summary.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return summary;
}

}  // namespace mtp::eval
