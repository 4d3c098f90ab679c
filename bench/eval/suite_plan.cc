#include "bench/eval/suite_plan.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <tuple>

#include "bench/eval/store_names.h"
#include "bench/eval/suite_costs.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "common/machine.h"
#include "policy/checkpoint.h"
#include "tasks/registry.h"

namespace mtp::eval {
namespace fs = std::filesystem;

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

int EpisodeSteps(const Suite& suite, const std::string& task) {
  return suite.episode_steps > 0 ? suite.episode_steps
                                 : 2 * tasks::MakeTask(task)->max_episode_steps();
}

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

SuiteLocks::SuiteLocks(const Suite& suite, const SuiteOptions& options) {
  const auto [out, store] = SuiteFolders(suite, options);
  results = std::make_unique<FolderLock>(out, "results folder");
  if (fs::weakly_canonical(out) != fs::weakly_canonical(store))
    store_lock = std::make_unique<FolderLock>(store, "store");
}

namespace {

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

// Every (task, method)'s checkpoint, and the trainings not finished yet. A method evaluated
// from a given file has nothing to train.
void PlanTrainings(const Suite& suite, SuitePlan* p) {
  for (const auto& task : suite.tasks) {
    for (size_t mi = 0; mi < suite.methods.size(); ++mi) {
      const SuiteMethod& m = suite.methods[mi];
      if (!m.checkpoint.empty()) {
        p->ckpt_of[{task, mi}] = m.checkpoint;
        continue;
      }
      Training t{task, CheckpointPath(p->store, suite, m, task), mi};
      const policy::PolicyConfig want = MethodConfig(suite, m, task);
      t.total_steps = want.train.iterations;
      if (fs::exists(t.ckpt)) t.done_steps = CheckedStoredSteps(t.ckpt, want);
      p->ckpt_of[{task, mi}] = t.ckpt;
      if (t.done_steps < t.total_steps) p->trainings.push_back(t);
    }
  }
}

// The identity of a cell of method `mi` on `task` (its record's name and "cell" block).
CellIdentity CellOf(const Suite& suite, size_t mi, const std::string& task,
                    const std::string& condition, int seed) {
  const SuiteMethod& m = suite.methods[mi];
  return {suite.name,
          task,
          m.name,
          m.policy,
          m.preset,
          condition,
          static_cast<std::uint64_t>(seed),
          m.label.empty() ? m.name : m.label,
          m.paper,
          suite.table,
          m.figure_x,
          static_cast<int>(mi)};
}

// Checks existing records against what this suite would make now; the checkpoint hashes it
// computes are kept for the next record of the same checkpoint.
class RecordChecker {
 public:
  RecordChecker(const Suite& suite, const SuitePlan& p)
      : suite_(suite), p_(p), batch_(ResolvedBatch(suite.Settings())) {}

  // Why the record `rec` (read from `where`) does not stand for cell `c` ("" = it does). Marks
  // `c` as an orphan when its checkpoint is not in the store.
  std::string Mismatch(PlannedCell* c, const nlohmann::json& rec, const std::string& where) {
    const std::string& ckpt = p_.ckpt_of.at({c->id.task, c->method});
    const int steps = EpisodeSteps(suite_, c->id.task);
    c->orphan = false;
    if (!fs::exists(ckpt)) {
      // A store without the checkpoint (a fresh clone: records are committed, the store is
      // not). The record stands if this suite's config and settings made it; whether its pair
      // still needs the training is decided once every cell is known (DropOrphanTrainings).
      c->orphan = true;
      policy::PolicyConfig want = MethodConfig(suite_, suite_.methods[c->method], c->id.task);
      const auto made = policy::ReadStoredConfig(rec.at("policy_config").get<std::string>(),
                                                 Msg(where, ": policy_config"));
      if (want.action_dim == 0) want.action_dim = made.action_dim;
      if (want.state_dim == 0) want.state_dim = made.state_dim;
      const std::string fp = RecordFingerprint(
          want, rec.at("checkpoint").at("hash").get<std::string>(), p_.settings, steps, batch_);
      return fp != RecordFingerprint(rec, where)
                 ? "it was made with another config or evaluation settings"
                 : "";
    }
    const bool training = std::any_of(p_.trainings.begin(), p_.trainings.end(),
                                      [&](const Training& t) { return t.ckpt == ckpt; });
    if (training) return Msg("its checkpoint '", ckpt, "' is not trained yet");
    if (!hash_.count(ckpt)) hash_[ckpt] = HashPolicyFile(ckpt);
    const auto meta = policy::ReadCheckpointMeta(ckpt);
    const std::string fp = RecordFingerprint(meta.config, hash_[ckpt], p_.settings, steps, batch_);
    if (fp == RecordFingerprint(rec, where)) return "";
    if (rec["checkpoint"]["hash"] != hash_[ckpt])
      return Msg("it was made from another checkpoint (",
                 rec["checkpoint"]["hash"].get<std::string>(), ", now ", hash_[ckpt], ")");
    return "it was made with another config or evaluation settings";
  }

 private:
  const Suite& suite_;
  const SuitePlan& p_;
  const int batch_;                          // the batch a record of this suite was run with
  std::map<std::string, std::string> hash_;  // checkpoint -> content hash
};

// The records of the suites a suite reuses (Suite::reuse), by the cell they are of.
class ReuseIndex {
 public:
  ReuseIndex(const Suite& suite, const std::string& out) : demos_(suite.demos) {
    for (size_t i = 0; i < suite.reuse.size(); ++i) Add(Folder(suite.reuse[i], out, i));
  }

  // The path of a record of another suite that stands for cell `c` ("" = none): the same task,
  // condition and sampling seed, made from a checkpoint of this suite's demonstration count,
  // and standing for `c` by `checker` (policy identity, checkpoint, evaluation settings).
  std::string Find(PlannedCell* c, RecordChecker* checker) const {
    const auto range = by_cell_.equal_range({c->id.task, c->id.condition, c->id.sampling_seed});
    for (auto it = range.first; it != range.second; ++it) {
      const auto& [path, rec] = it->second;
      const auto name =
          CheckpointName::Parse(fs::path(rec["checkpoint"].value("path", "")).filename().string());
      if (!name || name->demos != demos_) continue;
      if (checker->Mismatch(c, rec, Msg("record '", path, "'")).empty()) return path;
    }
    c->orphan = false;
    return "";
  }

 private:
  using Key = std::tuple<std::string, std::string, std::uint64_t>;  // task, condition, seed

  // `given` as a folder: a bare name beside `out`, else under results/; any other value as is.
  static std::string Folder(const std::string& given, const std::string& out, size_t i) {
    std::vector<fs::path> tried;
    if (given.find('/') == std::string::npos) {
      tried.push_back(fs::absolute(out).lexically_normal().parent_path() / given);
      tried.push_back(fs::path("results") / given);
    } else {
      tried.push_back(given);
    }
    for (const auto& t : tried)
      if (fs::is_directory(t / "records")) return t.string();
    throw InputError(Msg("reuse[", i, "]: '", given, "' is no results folder with records (",
                         tried.front().string(), ")"));
  }

  void Add(const std::string& folder) {
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(fs::path(folder) / "records"))
      if (e.path().extension() == ".json") files.push_back(e.path());
    std::sort(files.begin(), files.end());  // the first match wins: the same on every machine
    for (const auto& f : files) {
      nlohmann::json rec = ReadRecord(f.string());
      const CellIdentity id = CellIdentityFromJson(rec.at("cell"));
      by_cell_.emplace(Key{id.task, id.condition, id.sampling_seed},
                       std::make_pair(f.string(), std::move(rec)));
    }
  }

  int demos_;
  std::multimap<Key, std::pair<std::string, nlohmann::json>> by_cell_;
};

// Every cell of the suite, each existing record checked: a record that does not stand for its
// cell stops the plan (InputError naming it) unless --force redoes it.
void PlanCells(const Suite& suite, const SuiteOptions& options, SuitePlan* p) {
  RecordChecker checker(suite, *p);
  const ReuseIndex reuse(suite, p->out);
  for (const auto& task : suite.tasks) {
    for (size_t mi = 0; mi < suite.methods.size(); ++mi) {
      for (const auto& cond : suite.conditions) {
        for (int seed : suite.seeds) {
          PlannedCell c;
          c.method = mi;
          c.id = CellOf(suite, mi, task, cond, seed);
          c.record_path = (fs::path(p->records_dir) / RecordFileName(c.id)).string();
          if (!fs::exists(c.record_path)) {
            c.reuse_from = reuse.Find(&c, &checker);
            c.done = !c.reuse_from.empty();
          } else {
            const std::string where = Msg("record '", c.record_path, "'");
            std::string why = checker.Mismatch(&c, ReadRecord(c.record_path), where);
            // An orphan record cannot be checked against its checkpoint: --force redoes it.
            if (why.empty() && c.orphan && options.force)
              why = "its checkpoint is not in the store";
            if (why.empty()) {
              c.done = true;
            } else if (!options.force) {
              throw InputError(Msg("record '", c.record_path, "' does not match this suite: ", why,
                                   "; nothing was overwritten (pass --force to redo it)"));
            }
          }
          p->cells.push_back(c);
        }
      }
    }
  }
}

// A pair whose checkpoint is not in the store: when every cell has its record, the records
// stand and nothing is trained; otherwise it is trained and all its cells are redone, so that
// every record of the pair comes from the checkpoint the store then holds.
void DropOrphanTrainings(const Suite& suite, SuitePlan* p) {
  auto& trainings = p->trainings;
  for (auto t = trainings.begin(); t != trainings.end();) {
    bool all = true, any = false;
    for (const auto& c : p->cells) {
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
    for (auto& c : p->cells) {
      if (c.method != t->method || c.id.task != t->task || !c.done) continue;
      if (c.reuse_from.empty())
        spdlog::info("record '{}' is redone: its checkpoint is trained anew", c.record_path);
      c.done = false;
      c.reuse_from.clear();
    }
    ++t;
  }
}

// Demonstrations are made for the tasks that train.
void PlanDemos(const Suite& suite, SuitePlan* p) {
  for (const auto& task : suite.tasks) {
    const bool trains = std::any_of(p->trainings.begin(), p->trainings.end(),
                                    [&](const Training& t) { return t.task == task; });
    if (trains && DemosFile(DemosDir(p->store, task, suite.demos, suite.world_config)).empty())
      p->demos_missing.push_back(task);
  }
}

// The job graph, in the order one process runs it: demos, then per (task, method) its training
// and its missing cells.
void BuildJobs(const Suite& suite, const CostModel& costs, SuitePlan* p) {
  std::map<std::string, int> demos_job;
  for (const auto& task : p->demos_missing) {
    SuiteJob j;
    j.kind = SuiteJob::Kind::kDemos;
    j.name = Msg("demos ", task);
    j.task = task;
    j.cost = suite.demos * 0.3;  // 50 PushCube demos with 128 px frames: 15 s, loaded
    demos_job[task] = static_cast<int>(p->jobs.size());
    p->jobs.push_back(j);
  }
  for (const auto& task : suite.tasks) {
    for (size_t mi = 0; mi < suite.methods.size(); ++mi) {
      const SuiteMethod& m = suite.methods[mi];
      const policy::PolicyConfig config =
          m.checkpoint.empty() ? MethodConfig(suite, m, task)
                               : policy::ReadCheckpointMeta(p->ckpt_of.at({task, mi})).config;
      int train_job = -1;
      for (size_t ti = 0; ti < p->trainings.size(); ++ti) {
        const Training& t = p->trainings[ti];
        if (t.task != task || t.method != mi) continue;
        SuiteJob j;
        j.kind = SuiteJob::Kind::kTrain;
        j.name = Msg("train ", task, " ", m.name);
        j.task = task;
        j.method = mi;
        j.index = ti;
        j.cost = (t.total_steps - t.done_steps) * costs.TrainStep(config, m.preset);
        if (demos_job.count(task)) j.deps.push_back(demos_job[task]);
        train_job = static_cast<int>(p->jobs.size());
        p->jobs.push_back(j);
      }
      for (size_t ci = 0; ci < p->cells.size(); ++ci) {
        const PlannedCell& c = p->cells[ci];
        if (c.done || c.method != mi || c.id.task != task) continue;
        SuiteJob j;
        j.kind = SuiteJob::Kind::kCell;
        j.name = Msg("cell ", task, " ", m.name, " ", c.id.condition, " seed ", c.id.sampling_seed);
        j.task = task;
        j.method = mi;
        j.index = ci;
        j.cost = suite.episodes * EpisodeSteps(suite, task) * costs.EvalStep(config, m.preset);
        if (train_job >= 0) j.deps.push_back(train_job);
        p->jobs.push_back(j);
        ++p->todo;
      }
    }
  }
}

// Sums the jobs' costs into p->estimated_seconds (demos, trainings, cells: the estimate does
// not depend on the job order); returns the cells' share.
double Estimate(SuitePlan* p) {
  double est = 0.0, eval_est = 0.0;
  for (const auto kind : {SuiteJob::Kind::kDemos, SuiteJob::Kind::kTrain})
    for (const auto& j : p->jobs)
      if (j.kind == kind) est += j.cost;
  for (const auto& j : p->jobs)
    if (j.kind == SuiteJob::Kind::kCell) eval_est += j.cost;
  p->estimated_seconds = est + eval_est;
  return eval_est;
}

// What the work done so far took: the evaluation wall time of the recorded cells (their
// records) and the training time of the checkpoints the rows evaluate (their logs).
void PrintMeasured(const SuitePlan& p) {
  int done = 0;
  double eval_seconds = 0.0;
  for (const auto& c : p.cells) {
    if (!c.done) continue;
    ++done;
    try {
      const std::string& rec = c.reuse_from.empty() ? c.record_path : c.reuse_from;
      eval_seconds += ReadRecord(rec)["provenance"].value("wall_seconds", 0.0);
    } catch (const std::exception&) {
    }
  }
  int logs = 0;
  double train_seconds = 0.0;
  for (const auto& [pair, ckpt] : p.ckpt_of) {
    const TrainingLogTime t = ReadTrainingLogTime(ckpt + ".log.csv");
    if (t.steps <= 0) continue;
    ++logs;
    train_seconds += t.seconds;
  }
  if (done == 0 && logs == 0) return;
  std::printf(
      "  measured  %d cells recorded: %s of evaluation (their records); %d checkpoints' "
      "training: %s (their logs; one shared with another suite counts in each)\n",
      done, FormatDuration(eval_seconds).c_str(), logs, FormatDuration(train_seconds).c_str());
}

void PrintPlan(const Suite& suite, const SuiteOptions& options, const CostModel& costs,
               const SuitePlan& p, double eval_est) {
  std::printf("suite %s -> %s (store %s)\n", suite.name.c_str(), p.out.c_str(), p.store.c_str());
  for (const auto& j : p.jobs) {
    if (j.kind == SuiteJob::Kind::kDemos) {
      std::printf("  demos     %-15s %3d episodes                      ~%s\n", j.task.c_str(),
                  suite.demos, FormatDuration(j.cost).c_str());
    }
  }
  for (const auto& j : p.jobs) {
    if (j.kind != SuiteJob::Kind::kTrain) continue;
    const Training& t = p.trainings[j.index];
    const SuiteMethod& m = suite.methods[t.method];
    std::printf("  train     %-15s %-22s %6lld/%lld steps  ~%-9s %s\n", t.task.c_str(),
                (m.policy + "/" + m.preset).c_str(), static_cast<long long>(t.done_steps),
                static_cast<long long>(t.total_steps), FormatDuration(j.cost).c_str(),
                fs::path(t.ckpt).filename().c_str());
  }
  const auto reused = std::count_if(p.cells.begin(), p.cells.end(),
                                    [](const PlannedCell& c) { return !c.reuse_from.empty(); });
  if (reused > 0)
    std::printf("  reuse     %ld cells' records from other suites (reuse: in the suite file)\n",
                static_cast<long>(reused));
  std::printf("  evaluate  %d of %zu cells (%d episodes each)         ~%s\n", p.todo,
              p.cells.size(), suite.episodes, FormatDuration(eval_est).c_str());
  std::printf("  estimated %s (per-step costs from %s)\n",
              FormatDuration(p.estimated_seconds).c_str(),
              costs.eval_step.empty() && costs.train_step.empty()
                  ? "built-in 2-core defaults"
                  : "earlier records/training logs, built-in defaults elsewhere");
  PrintMeasured(p);
  if (options.plan_only) {
    const SimulatedSchedule s = SimulateSchedule(p.jobs, options.plan_ranks);
    std::printf("  schedule  %zu jobs on %d rank%s: ~%s wall, %.1f%% idle\n", p.jobs.size(),
                s.ranks, s.ranks == 1 ? "" : "s", FormatDuration(s.wall_seconds).c_str(),
                100.0 * s.idle_share);
  }
  std::fflush(stdout);
}

}  // namespace

void WriteReusedRecords(const SuitePlan& p) {
  const fs::path results_root = fs::absolute(p.out).lexically_normal().parent_path();
  for (const auto& c : p.cells) {
    if (!c.done || c.reuse_from.empty()) continue;
    nlohmann::json rec = ReadRecord(c.reuse_from);
    rec["cell"] = CellIdentityJson(c.id);
    rec["provenance"]["reused_from"] =
        fs::absolute(c.reuse_from).lexically_normal().lexically_relative(results_root).string();
    WriteJsonAtomic(c.record_path, rec);
  }
}

SuitePlan MakePlan(const Suite& suite, const SuiteOptions& options, bool print) {
  SuitePlan p;
  CheckThreads(options.threads, "--threads");
  std::tie(p.out, p.store) = SuiteFolders(suite, options);
  p.records_dir = (fs::path(p.out) / "records").string();
  p.settings = suite.Settings();
  p.settings.threads = options.threads;
  p.settings.egl_device = options.egl_device;
  const CostModel costs =
      MeasureCosts(fs::absolute(p.out).lexically_normal().parent_path().string(), p.store);
  PlanTrainings(suite, &p);
  PlanCells(suite, options, &p);
  DropOrphanTrainings(suite, &p);
  PlanDemos(suite, &p);
  BuildJobs(suite, costs, &p);
  const double eval_est = Estimate(&p);
  if (print) PrintPlan(suite, options, costs, p, eval_est);
  return p;
}

}  // namespace mtp::eval
