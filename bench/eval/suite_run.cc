// RunSuite: the plan's jobs run in one process (progress bars, tables after each pair) or over
// MPI ranks (rank 0 schedules and works on a thread of its own; every rank writes the same
// atomic outputs).
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "bench/eval/gt_flow.h"
#include "bench/eval/job_graph.h"
#include "bench/eval/mpi_comm.h"
#include "bench/eval/plot.h"
#include "bench/eval/record.h"
#include "bench/eval/suite.h"
#include "bench/eval/suite_plan.h"
#include "bench/eval/tables.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "common/exit_code.h"
#include "common/files.h"
#include "common/progress.h"
#include "policy/checkpoint.h"
#include "policy/policy.h"
#include "policy/trainer.h"
#include "sim/render/renderer.h"
#include "tasks/dataset_reader.h"
#include "tasks/demos.h"

namespace mtp::eval {
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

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
  WriteReusedRecords(p);

  // The plan (every cell of the suite) lets tables mark the cells still missing.
  nlohmann::json plan = nlohmann::json::array();
  for (const auto& c : p.cells) plan.push_back(CellIdentityJson(c.id));
  WriteJsonAtomic((fs::path(p.out) / "plan.json").string(), {{"suite", suite.name},
                                                             {"table", suite.table},
                                                             {"title", suite.title},
                                                             {"tasks", suite.tasks},
                                                             {"conditions", suite.conditions},
                                                             {"differences", suite.differences},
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
    std::unique_ptr<ProgressBar> bar;
    if (options_.progress) bar = std::make_unique<ProgressBar>("demos " + task, suite_.demos);
    const auto st = tasks::GenerateDemos(dc, renderer_.get(), [&](int kept, int /*tried*/) {
      if (bar) bar->Update(kept);
    });
    if (bar) bar->Finish(Msg(st.kept, "/", st.tried, " kept"));
    fs::rename(dc.out_dir, dir);
    spdlog::info("demos {} -> {}: {} kept of {} tried", task, dir, st.kept, st.tried);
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
    config_yaml_ = policy::StoredConfigText(meta.config);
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
    if (!bar && options.progress) {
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
      if (!bar) return;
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
      if (bar)
        bar->Finish(
            Msg("cells ", cells_done, "/", p.todo, ", success ", successes, "/", episodes_done));
      bar.reset();
      WriteTables(p.out);
    }
  }
}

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
      PrintError(Msg("job '", jobs[job].name, "' failed on rank ", rank, ": ", error));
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
    if (rank == 0) PrintError(error.empty() ? "planning failed on another rank" : error);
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
      PrintError(e.what());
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
