// `mtpbench flow-accuracy`: end-point error and time of every flow method on
//   (1) synthetic textured motions with exact analytic ground truth (flow/synthetic.h), and
//   (2) consecutive frame pairs of scripted-expert rollouts of the five tasks, with the
//       renderer's ground-truth flow (sim/render/gt_flow.h),
// written to results/flow_accuracy.md with how it was made.
#include <sys/utsname.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <numeric>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <spdlog/spdlog.h>
#include <sstream>

#include "bench/cli/commands.h"
#include "common/config.h"
#include "common/error.h"
#include "flow/estimator.h"
#include "flow/flo_io.h"
#include "flow/synthetic.h"
#include "flow/tvl1_fast.h"
#include "sim/render/gt_flow.h"
#include "sim/render/renderer.h"
#include "tasks/env.h"
#include "tasks/registry.h"
#include "tasks/task.h"

namespace mtp::cli {
namespace {

struct Pair {
  std::string group;  // "synthetic" or the task name
  std::string name;
  cv::Mat prev, next, truth, valid;
};

struct Result {
  double epe_all = 0, epe_valid = 0, ms = 0;
};

struct Args {
  std::string out = "results/flow_accuracy.md";
  std::vector<std::string> methods = flow::FlowMethods();
  int size = 128;
  int seeds = 2;
  int pairs_per_task = 6;
  int stride = 6;
  std::uint64_t seed = 0;
  bool rollouts = true;
  std::string write_test_data;
  int test_pairs_per_task = 1;
  std::string command;
};

std::string Shell(const std::string& cmd) {
  std::string out;
  if (FILE* p = ::popen(cmd.c_str(), "r")) {
    char buf[256];
    while (std::fgets(buf, sizeof buf, p)) out += buf;
    ::pclose(p);
  }
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  return out;
}

std::string CpuModel() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown CPU";
}

std::vector<Pair> SyntheticPairs(const Args& a) {
  std::vector<Pair> pairs;
  for (const flow::MotionSpec& m : flow::StandardMotions())
    for (int s = 0; s < a.seeds; ++s) {
      flow::FlowPair p = flow::MakeSyntheticPair(m, a.size, a.seed * 1000 + 17 + s);
      pairs.push_back({"synthetic", m.name + " seed " + std::to_string(s), p.prev, p.next,
                       p.truth, p.valid});
    }
  return pairs;
}

// Runs each task's scripted expert from one seed and keeps every `stride`-th consecutive frame
// pair (from step stride / 2 on) with the renderer's ground-truth flow, up to pairs_per_task.
std::vector<Pair> RolloutPairs(const Args& a, std::string* device) {
  std::vector<Pair> pairs;
  auto renderer = sim::Renderer::Create();
  *device = renderer->device_description();
  for (const std::string& task : tasks::TaskNames()) {
    tasks::EnvConfig ec;
    ec.task = task;
    tasks::Env env(ec, renderer.get());
    const std::uint64_t seed = a.seed * 1000 + 1;
    tasks::Observation obs = env.Reset(seed);
    auto expert = env.task().MakeExpert();
    std::mt19937_64 rng(seed);
    expert->Reset(env.world(), rng);
    const sim::Camera camera = env.task().policy_camera();
    sim::ScenePoses poses0, poses1;
    int kept = 0;
    for (int t = 0; t < env.max_episode_steps() && kept < a.pairs_per_task; ++t) {
      env.world().ScenePosesInto(&poses0);
      const Eigen::VectorXd action = expert->Act(env.world());
      tasks::StepResult r = env.Step(action);
      if (t % a.stride == a.stride / 2) {
        env.world().ScenePosesInto(&poses1);
        const sim::GtFlow gt =
            sim::RenderGtFlow(*renderer, env.world().scene(), poses0, poses1, camera);
        pairs.push_back({task, task + " step " + std::to_string(t), obs.rgb.clone(),
                         r.obs.rgb.clone(), gt.flow, gt.valid});
        ++kept;
      }
      obs = r.obs;
      if (r.truncated) break;
    }
    spdlog::info("flow-accuracy: {} pairs from a {} rollout", kept, task);
  }
  return pairs;
}

void WriteTestData(const std::vector<Pair>& pairs, const Args& a) {
  std::map<std::string, int> per_group;
  std::filesystem::create_directories(a.write_test_data);
  int i = 0;
  for (const Pair& p : pairs) {
    if (p.group == "synthetic" || per_group[p.group]++ >= a.test_pairs_per_task) continue;
    const std::string stem = a.write_test_data + "/rollout_" + std::to_string(i++);
    cv::Mat bgr;
    cv::cvtColor(p.prev, bgr, cv::COLOR_RGB2BGR);
    cv::imwrite(stem + "_a.png", bgr);
    cv::cvtColor(p.next, bgr, cv::COLOR_RGB2BGR);
    cv::imwrite(stem + "_b.png", bgr);
    flow::WriteFlo(stem + "_truth.flo", p.truth);
    cv::imwrite(stem + "_valid.png", p.valid);
    std::ofstream(stem + ".txt") << p.name << "\n";
  }
  spdlog::info("flow-accuracy: wrote {} test pairs to {}", i, a.write_test_data);
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  int n = 0;
  for (double x : v)
    if (std::isfinite(x)) s += x, ++n;
  return n ? s / n : NAN;
}

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

std::string F(double v, int prec = 3) {
  if (!std::isfinite(v)) return "n/a";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", prec, v);
  return buf;
}

void Run(const Args& a) {
  for (const std::string& m : a.methods) flow::MakeFlowEstimator(m);  // validates names
  std::vector<Pair> pairs = SyntheticPairs(a);
  std::string device, rollout_note;
  if (a.rollouts) {
    try {
      std::vector<Pair> r = RolloutPairs(a, &device);
      pairs.insert(pairs.end(), r.begin(), r.end());
    } catch (const SystemError& e) {
      rollout_note = std::string("rollout pairs skipped: ") + e.what();
      spdlog::warn("flow-accuracy: {}", rollout_note);
    }
  }
  if (!a.write_test_data.empty()) WriteTestData(pairs, a);

  // results[method][pair]
  std::map<std::string, std::vector<Result>> results;
  std::map<std::string, double> fast_iters;
  for (const std::string& m : a.methods) {
    auto est = flow::MakeFlowEstimator(m);
    est->Compute(pairs[0].prev, pairs[0].next);  // warm-up: allocation, thread pool start
    for (const Pair& p : pairs) {
      const auto t0 = std::chrono::steady_clock::now();
      const cv::Mat f = est->Compute(p.prev, p.next);
      const double ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      results[m].push_back({flow::MeanEndPointError(f, p.truth),
                            flow::MeanEndPointError(f, p.truth, p.valid), ms});
    }
    spdlog::info("flow-accuracy: {} done", m);
  }

  std::vector<std::string> groups;
  for (const Pair& p : pairs)
    if (std::find(groups.begin(), groups.end(), p.group) == groups.end()) groups.push_back(p.group);
  auto collect = [&](const std::string& m, const std::string& group, bool rollouts_only,
                     double Result::*field) {
    std::vector<double> v;
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      const bool synthetic = pairs[i].group == "synthetic";
      if (!group.empty() && pairs[i].group != group) continue;
      if (group.empty() && rollouts_only == synthetic) continue;
      v.push_back(results[m][i].*field);
    }
    return v;
  };
  const bool have_rollouts = groups.size() > 1;
  const bool has_tvl1 = results.count("tvl1") > 0;

  std::ostringstream md;
  md << "# Optical-flow accuracy and speed\n\n";
  md << "End-point error (EPE, px; mean over pixels) and time per " << a.size << "x" << a.size
     << " frame pair of every flow method. *valid*: pixels where the ground truth is defined "
        "and the point stays visible in the second frame; *all*: every pixel (for rollouts the "
        "renderer's flow is 0 where frame t shows no surface).\n\n";
  md << "## How this was made\n\n";
  md << "- command: `" << a.command << "`\n";
  md << "- commit: " << Shell("git -C '" + ProjectRoot() + "' rev-parse --short HEAD 2>/dev/null")
     << (Shell("git -C '" + ProjectRoot() + "' status --porcelain --untracked-files=no 2>/dev/null").empty()
             ? ""
             : " (with uncommitted changes)")
     << "\n";
  {
    char buf[64];
    const std::time_t now = std::time(nullptr);
    std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S UTC", std::gmtime(&now));
    md << "- date: " << buf << "\n";
  }
  struct utsname u;
  ::uname(&u);
  md << "- machine: " << CpuModel() << ", " << cv::getNumberOfCPUs() << " logical CPUs, "
     << u.sysname << " " << u.release << "; OpenCV " << CV_VERSION << " with "
     << cv::getNumThreads() << " threads (tvl1, dis, farneback use them; fast is "
                               "single-threaded)\n";
  md << "- pairs: " << collect(a.methods[0], "synthetic", false, &Result::ms).size()
     << " synthetic (" << flow::StandardMotions().size() << " motions x " << a.seeds
     << " seeds, exact analytic truth)";
  if (have_rollouts)
    md << ", " << collect(a.methods[0], "", true, &Result::ms).size()
       << " rollout pairs (scripted expert, seed " << a.seed * 1000 + 1 << ", every " << a.stride
       << "th step, up to " << a.pairs_per_task << " per task; renderer: " << device << ")";
  md << "\n";
  if (!rollout_note.empty()) md << "- " << rollout_note << "\n";
  md << "- times: one Compute per pair after one warm-up call, wall clock, on a machine shared "
        "with other jobs (medians are more robust than means).\n\n";

  md << "## Summary\n\n| method | synthetic EPE valid | rollout EPE valid | rollout EPE all | "
        "median ms / pair | mean ms / pair | speed-up vs tvl1 |\n|---|---|---|---|---|---|---|\n";
  const double tvl1_ms = has_tvl1 ? Median(collect("tvl1", "", false, &Result::ms)) : NAN;
  for (const std::string& m : a.methods) {
    std::vector<double> all_ms;
    for (const auto& r : results[m]) all_ms.push_back(r.ms);
    const double med = Median(all_ms);
    md << "| " << m << " | " << F(Mean(collect(m, "synthetic", false, &Result::epe_valid)))
       << " | " << (have_rollouts ? F(Mean(collect(m, "", true, &Result::epe_valid))) : "n/a")
       << " | " << (have_rollouts ? F(Mean(collect(m, "", true, &Result::epe_all))) : "n/a")
       << " | " << F(med, 2) << " | " << F(Mean(all_ms), 2) << " | "
       << (has_tvl1 ? F(tvl1_ms / med, 1) + "x" : "n/a")
       << " |\n";
  }
  if (has_tvl1 && results.count("fast")) {
    const std::string basis = have_rollouts ? "rollout" : "synthetic";
    const double ref = have_rollouts ? Mean(collect("tvl1", "", true, &Result::epe_valid))
                                     : Mean(collect("tvl1", "synthetic", false, &Result::epe_valid));
    const double our = have_rollouts ? Mean(collect("fast", "", true, &Result::epe_valid))
                                     : Mean(collect("fast", "synthetic", false, &Result::epe_valid));
    std::vector<double> fast_ms;
    for (const auto& r : results["fast"]) fast_ms.push_back(r.ms);
    const double speedup = tvl1_ms / Median(fast_ms);
    md << "\n**Target** (issue 5): fast >= 20x faster than tvl1 at 128 px with EPE <= 1.1x "
          "tvl1's on the rollout pairs. Measured here: "
       << F(speedup, 1) << "x faster, EPE ratio " << F(our / ref, 3) << " on the " << basis
       << " pairs (valid pixels) -> "
       << ((speedup >= 20 && our <= 1.1 * ref) ? "**met**" : "**not met**") << ".\n";
  }

  for (const bool rollout_table : {false, true}) {
    if (rollout_table && !have_rollouts) continue;
    md << "\n## " << (rollout_table ? "Rollout pairs, per task" : "Synthetic motions")
       << " (EPE on valid pixels / all pixels)\n\n| " << (rollout_table ? "task" : "motion")
       << " | pairs |";
    for (const auto& m : a.methods) md << " " << m << " |";
    md << "\n|---|---|";
    for (std::size_t i = 0; i < a.methods.size(); ++i) md << "---|";
    md << "\n";
    std::vector<std::string> rows;
    if (rollout_table) {
      for (const auto& g : groups)
        if (g != "synthetic") rows.push_back(g);
    } else {
      for (const auto& m : flow::StandardMotions()) rows.push_back(m.name);
    }
    for (const std::string& row : rows) {
      std::vector<std::size_t> idx;
      for (std::size_t i = 0; i < pairs.size(); ++i) {
        const bool match = rollout_table ? pairs[i].group == row
                                         : (pairs[i].group == "synthetic" &&
                                            pairs[i].name.rfind(row + " ", 0) == 0);
        if (match) idx.push_back(i);
      }
      md << "| " << row << " | " << idx.size() << " |";
      for (const auto& m : a.methods) {
        std::vector<double> v, w;
        for (std::size_t i : idx) {
          v.push_back(results[m][i].epe_valid);
          w.push_back(results[m][i].epe_all);
        }
        md << " " << F(Mean(v)) << " / " << F(Mean(w)) << " |";
      }
      md << "\n";
    }
  }
  md << "\nReproduce: `" << a.command << "` (Release build).\n";

  const std::string out = a.out;
  std::ofstream f(out);
  if (!f) throw SystemError(Msg("cannot write '", out, "'"));
  f << md.str();
  std::printf("%s", md.str().c_str());
  spdlog::info("flow-accuracy: wrote {}", out);
}

}  // namespace

void AddFlowAccuracyCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "flow-accuracy", "EPE and time of every flow method on synthetic and rollout pairs");
  auto args = std::make_shared<Args>();
  cmd->add_option("--out", args->out, "markdown report to write");
  cmd->add_option("--methods", args->methods, "methods to evaluate")
      ->check(CLI::IsMember(flow::FlowMethods()));
  cmd->add_option("--size", args->size, "synthetic image side, px")->check(CLI::Range(16, 1024));
  cmd->add_option("--seeds", args->seeds, "synthetic textures per motion")->check(CLI::Range(1, 100));
  cmd->add_option("--pairs-per-task", args->pairs_per_task, "rollout pairs per task")
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--stride", args->stride, "keep every stride-th step of a rollout")
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--seed", args->seed, "seed of the synthetic textures and the rollouts");
  cmd->add_flag("!--no-rollouts", args->rollouts, "synthetic pairs only (no renderer needed)");
  cmd->add_option("--write-test-data", args->write_test_data,
                  "also write the first rollout pair(s) of each task to this folder (the fixed "
                  "pairs of tests/data/flow)");
  cmd->add_option("--test-pairs-per-task", args->test_pairs_per_task, "pairs per task written");
  cmd->callback([args] {
    Args a = *args;
    std::ostringstream c;
    c << "mtpbench flow-accuracy --out " << a.out << " --size " << a.size << " --seeds "
      << a.seeds << " --pairs-per-task " << a.pairs_per_task << " --stride " << a.stride
      << " --seed " << a.seed << (a.rollouts ? "" : " --no-rollouts");
    if (a.methods != flow::FlowMethods()) {
      c << " --methods";
      for (const auto& m : a.methods) c << " " << m;
    }
    a.command = c.str();
    Run(a);
  });
}

}  // namespace mtp::cli
