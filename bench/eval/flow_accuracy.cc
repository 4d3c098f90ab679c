#include "bench/eval/flow_accuracy.h"

#include <ATen/ATen.h>
#include <spdlog/spdlog.h>
#include <sys/utsname.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "common/build_info.h"
#include "common/error.h"
#include "flow/estimator.h"
#include "flow/flo_io.h"
#include "flow/synthetic.h"
#include "policy/data.h"
#include "policy/flow_input.h"
#include "sim/render/gt_flow.h"
#include "sim/render/renderer.h"
#include "tasks/demos.h"
#include "tasks/env.h"
#include "tasks/registry.h"
#include "tasks/task.h"

namespace mtp::eval {
namespace {

struct Pair {
  std::string group;  // "synthetic" or the task name
  std::string name;
  cv::Mat prev, next, truth, valid;
  FlowPairScore gt;  // rollout pairs: the renderer's exact flow (EPE 0) and its time
};

// CPU time of the whole process (all threads, so OpenCV's workers count), ms.
double ProcessCpuMs() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

std::string CpuModel() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown CPU";
}

// The build's commit (common/build_info.h, `git describe --always --dirty`), with a dirty tree
// said in words.
std::string CommitNote() {
  std::string c = BuildCommit();
  const std::string dirty = "-dirty";
  if (c.size() > dirty.size() && c.compare(c.size() - dirty.size(), dirty.size(), dirty) == 0)
    return c.substr(0, c.size() - dirty.size()) + " (with uncommitted changes)";
  return c;
}

std::vector<Pair> SyntheticPairs(const FlowAccuracyOptions& a) {
  std::vector<Pair> pairs;
  for (const flow::MotionSpec& m : flow::StandardMotions())
    for (int s = 0; s < a.seeds; ++s) {
      flow::FlowPair p = flow::MakeSyntheticPair(m, a.size, a.seed * 1000 + 17 + s);
      pairs.push_back({"synthetic",
                       m.name + " seed " + std::to_string(s),
                       p.prev,
                       p.next,
                       p.truth,
                       p.valid,
                       {}});
    }
  return pairs;
}

// A rollout frame (CV_8UC3 at the camera's size) as a policy with obs.image_size = size sees it:
// policy::ResizeFrames' area filter.
cv::Mat PolicyFrame(const cv::Mat& rgb, int size) {
  if (rgb.rows == size && rgb.cols == size) return rgb.clone();
  const cv::Mat c = rgb.isContinuous() ? rgb : rgb.clone();
  const at::Tensor chw = at::from_blob(c.data, {c.rows, c.cols, 3}, at::kByte).permute({2, 0, 1});
  return policy::ChwFrameToMat(policy::ResizeFrames(chw.unsqueeze(0).contiguous(), size)[0]);
}

// The renderer's flow at the policies' side (policy::ResizeGroundTruthFlow); a pixel is valid
// where its whole area is.
sim::GtFlow PolicyGtFlow(const sim::GtFlow& gt, int size) {
  if (gt.flow.rows == size && gt.flow.cols == size) return gt;
  const cv::Mat f = gt.flow.isContinuous() ? gt.flow : gt.flow.clone();
  sim::GtFlow out;
  out.flow =
      policy::ResizeGroundTruthFlow(at::from_blob(f.data, {f.rows, f.cols, 2}, at::kFloat), size);
  cv::Mat area;
  cv::resize(gt.valid, area, cv::Size(size, size), 0, 0, cv::INTER_AREA);
  out.valid = area == 255;
  return out;
}

// The renderer's truth between two poses at side a.size, rendered a.repeat times; the fastest
// wall and CPU time go to `time`.
sim::GtFlow TimedGtFlow(sim::Renderer& renderer, const sim::SceneDescription& scene,
                        const sim::ScenePoses& poses0, const sim::ScenePoses& poses1,
                        const sim::Camera& camera, const FlowAccuracyOptions& a,
                        FlowPairScore* time) {
  time->ms = time->cpu_ms = INFINITY;
  sim::GtFlow gt;
  for (int rep = 0; rep < a.repeat; ++rep) {
    const double c0 = ProcessCpuMs();
    const auto t0 = std::chrono::steady_clock::now();
    gt = PolicyGtFlow(sim::RenderGtFlow(renderer, scene, poses0, poses1, camera), a.size);
    time->ms = std::min(
        time->ms,
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    time->cpu_ms = std::min(time->cpu_ms, ProcessCpuMs() - c0);
  }
  return gt;
}

// Runs each task's scripted expert from one seed and keeps every `stride`-th consecutive frame
// pair (from step stride / 2 on) with the renderer's ground-truth flow, up to pairs_per_task,
// at side a.size; the truth is rendered `repeat` times and the fastest counts.
std::vector<Pair> RolloutPairs(const FlowAccuracyOptions& a, std::string* device) {
  std::vector<Pair> pairs;
  auto renderer = sim::Renderer::Create();
  *device = renderer->device_description();
  for (const std::string& task : tasks::TaskNames()) {
    tasks::EnvConfig ec;
    ec.task = task;
    ec.condition = a.condition;
    tasks::Env env(ec, renderer.get());
    int kept = 0;
    for (int e = 0; e < a.episodes; ++e) {
      const std::uint64_t seed = a.seed * 1000 + 1 + e;
      tasks::ExpertRunner expert(env, seed);  // the dataset's episode of this seed
      tasks::EnvObservation obs = expert.reset_observation();
      const sim::Camera camera = env.task().policy_camera();
      sim::ScenePoses poses0, poses1;
      int in_episode = 0;
      for (int t = 0; !expert.done() && in_episode < a.pairs_per_episode; ++t) {
        env.world().ScenePosesInto(&poses0);
        tasks::StepResult r = expert.Step();
        if (t % a.stride == a.stride / 2) {
          env.world().ScenePosesInto(&poses1);
          Pair p{task,
                 task + " seed " + std::to_string(seed) + " step " + std::to_string(t),
                 PolicyFrame(obs.rgb, a.size),
                 PolicyFrame(r.obs.rgb, a.size),
                 {},
                 {},
                 {}};
          const sim::GtFlow gt =
              TimedGtFlow(*renderer, env.world().scene(), poses0, poses1, camera, a, &p.gt);
          p.truth = gt.flow;
          p.valid = gt.valid;
          pairs.push_back(p);
          ++in_episode;
        }
        obs = r.obs;
        if (r.truncated) break;
      }
      kept += in_episode;
    }
    spdlog::info("flow-accuracy: {} pairs from {} {} rollouts", kept, a.episodes, task);
  }
  return pairs;
}

void WriteTestData(const std::vector<Pair>& pairs, const FlowAccuracyOptions& a) {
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

// The rollout pixels' EPE by band of true speed: one row per band pooled over every task (with
// its share of the pixels), then one row per task and one for all tasks over the moving bands.
std::string SpeedBandTables(const FlowAccuracyResult& r) {
  const std::vector<double>& e = kRolloutSpeedEdges;
  auto pooled = [&](const std::string& m, const std::string& task, std::size_t first,
                    std::size_t last) {  // bands [first, last): EPE sum and pixels
    double sum = 0;
    long pixels = 0;
    for (const auto& [t, bands] : r.speed_bands.at(m))
      if (task.empty() || t == task)
        for (std::size_t b = first; b < last && b < bands.pixels.size(); ++b)
          sum += bands.epe_sum[b], pixels += bands.pixels[b];
    return std::make_pair(sum, pixels);
  };
  const std::string& m0 = r.methods[0];
  const long total = pooled(m0, "", 0, e.size() + 1).second;
  std::ostringstream md;
  md << "\n## Rollout pixels by true speed (EPE on valid pixels, pooled over every rollout "
        "pair)\n\nThe mean EPE above is mostly static pixels; this splits it by the "
        "renderer's speed |truth| at "
     << r.size << " px.\n\n| true speed, px | pixels | share |";
  for (const auto& m : r.methods) md << " " << m << " |";
  md << "\n|---|---|---|";
  for (std::size_t i = 0; i < r.methods.size(); ++i) md << "---|";
  md << "\n";
  for (std::size_t b = 0; b <= e.size(); ++b) {
    const long n = pooled(m0, "", b, b + 1).second;
    const std::string band = b == e.size() ? ">= " + F(e[b - 1], 2)
                                           : (b == 0 ? "0" : F(e[b - 1], 2)) + " - " + F(e[b], 2);
    md << "| " << band << " | " << n << " | " << F(total ? 100.0 * n / total : NAN, 1) << "% |";
    for (const auto& m : r.methods) {
      const auto [sum, pixels] = pooled(m, "", b, b + 1);
      md << " " << F(pixels ? sum / pixels : NAN) << " |";
    }
    md << "\n";
  }
  md << "\n### Moving pixels (true speed >= " << F(e[kFirstMovingBand - 1], 2)
     << " px) per task\n\n| task | pixels |";
  for (const auto& m : r.methods) md << " " << m << " |";
  md << "\n|---|---|";
  for (std::size_t i = 0; i < r.methods.size(); ++i) md << "---|";
  md << "\n";
  std::vector<std::string> rows;
  for (const auto& [task, unused] : r.speed_bands.at(m0)) rows.push_back(task);
  rows.push_back("");  // every task
  for (const std::string& task : rows) {
    md << "| " << (task.empty() ? "all tasks" : task) << " | "
       << pooled(m0, task, kFirstMovingBand, e.size() + 1).second << " |";
    for (const auto& m : r.methods) {
      const auto [sum, pixels] = pooled(m, task, kFirstMovingBand, e.size() + 1);
      md << " " << F(pixels ? sum / pixels : NAN) << " |";
    }
    md << "\n";
  }
  return md.str();
}
}  // namespace

FlowAccuracyResult RunFlowAccuracy(const FlowAccuracyOptions& options) {
  FlowAccuracyOptions a = options;
  if (a.methods.empty()) a.methods = flow::FlowMethods();
  for (const std::string& m : a.methods) flow::MakeFlowEstimator(m);  // validates names
  std::vector<Pair> pairs = SyntheticPairs(a);
  FlowAccuracyResult out;
  out.methods = a.methods;
  std::string& device = out.device;
  std::string& rollout_note = out.rollout_note;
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
  std::map<std::string, std::vector<FlowPairScore>>& results = out.scores;
  for (const std::string& m : a.methods) {
    auto est = flow::MakeFlowEstimator(m);
    est->Compute(pairs[0].prev, pairs[0].next);  // warm-up: allocation, thread pool start
    for (const Pair& p : pairs) {
      cv::Mat f;
      double ms = INFINITY, cpu = INFINITY;
      for (int r = 0; r < a.repeat; ++r) {
        const double c0 = ProcessCpuMs();
        const auto t0 = std::chrono::steady_clock::now();
        f = est->Compute(p.prev, p.next);
        ms = std::min(
            ms, std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                    .count());
        cpu = std::min(cpu, ProcessCpuMs() - c0);
      }
      results[m].push_back({flow::MeanEndPointError(f, p.truth),
                            flow::MeanEndPointError(f, p.truth, p.valid), ms, cpu});
      if (p.group != "synthetic")
        flow::AccumulateEndPointErrorBySpeed(f, p.truth, p.valid, kRolloutSpeedEdges,
                                             &out.speed_bands[m][p.group]);
    }
    spdlog::info("flow-accuracy: {} done", m);
  }
  for (const Pair& p : pairs) {
    out.pairs.push_back({p.group, p.name});
    if (p.group != "synthetic") out.gt.push_back(p.gt);
  }
  out.size = a.size;
  return out;
}

std::string FlowAccuracyMarkdown(const FlowAccuracyResult& result, const FlowAccuracyOptions& a,
                                 const std::string& command) {
  const std::vector<FlowAccuracyPair>& pairs = result.pairs;
  const std::vector<std::string>& methods = result.methods;
  const std::string& device = result.device;
  const std::string& rollout_note = result.rollout_note;
  // A copy: operator[] below, as on the run's own map.
  std::map<std::string, std::vector<FlowPairScore>> results = result.scores;
  std::vector<std::string> groups;
  for (const FlowAccuracyPair& p : pairs)
    if (std::find(groups.begin(), groups.end(), p.group) == groups.end()) groups.push_back(p.group);
  auto collect = [&](const std::string& m, const std::string& group, bool rollouts_only,
                     double FlowPairScore::*field) {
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
  md << "- command: `" << command << "`\n";
  md << "- commit: " << CommitNote() << "\n";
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
     << cv::getNumThreads()
     << " threads (tvl1, dis, farneback use them; fast is "
        "single-threaded)\n";
  md << "- pairs: " << collect(methods[0], "synthetic", false, &FlowPairScore::ms).size()
     << " synthetic (" << flow::StandardMotions().size() << " motions x " << a.seeds
     << " seeds, exact analytic truth)";
  if (have_rollouts)
    md << ", " << collect(methods[0], "", true, &FlowPairScore::ms).size()
       << " rollout pairs (scripted experts, " << a.episodes << " episodes per task from seed "
       << a.seed * 1000 + 1 << ", every " << a.stride << "th step, up to " << a.pairs_per_episode
       << " per episode; frames and truth at " << a.size
       << " px as a policy with that obs.image_size sees them; condition " << a.condition
       << "; renderer: " << device << ")";
  md << "\n";
  if (!rollout_note.empty()) md << "- " << rollout_note << "\n";
  {
    std::ifstream la("/proc/loadavg");
    std::string l1;
    la >> l1;
    md << "- times: wall clock of one Compute per pair, the fastest of " << a.repeat
       << " runs, after one warm-up call; the machine is shared with other jobs (load average "
       << l1 << " when the report was written), so compare methods within this report.\n\n";
  }

  md << "## Summary\n\n| method | synthetic EPE valid | rollout EPE valid | rollout EPE all | "
        "median wall ms / pair | median CPU ms / pair (all threads) | speed-up vs tvl1 (wall) "
        "|\n|---|---|---|---|---|---|---|\n";
  auto all_of = [&](const std::string& m, double FlowPairScore::*field) {
    std::vector<double> v;
    for (const auto& r : results[m]) v.push_back(r.*field);
    return v;
  };
  const double tvl1_ms = has_tvl1 ? Median(all_of("tvl1", &FlowPairScore::ms)) : NAN;
  for (const FlowMethodSummary& s : SummarizeFlowAccuracy(result)) {
    md << "| " << (s.method == "gt" ? "gt (the renderer's exact flow)" : s.method) << " | "
       << F(s.synthetic_epe_valid) << " | " << F(s.rollout_epe_valid) << " | "
       << F(s.rollout_epe_all) << " | " << F(s.wall_ms, 2) << " | " << F(s.cpu_ms, 2) << " | "
       << (has_tvl1 ? F(tvl1_ms / s.wall_ms, 1) + "x" : "n/a") << " |\n";
  }
  if (!result.gt.empty())
    md << "\ngt is the ground truth itself (EPE 0 by construction), timed as rendering it (depth "
          "and segmentation of both frames) and resizing it to "
       << a.size << " px: what the `gt` flow method (mtp_gt) costs a rollout step.\n";
  if (has_tvl1 && results.count("fast")) {
    const std::string basis = have_rollouts ? "rollout" : "synthetic";
    const double ref = have_rollouts
                           ? Mean(collect("tvl1", "", true, &FlowPairScore::epe_valid))
                           : Mean(collect("tvl1", "synthetic", false, &FlowPairScore::epe_valid));
    const double our = have_rollouts
                           ? Mean(collect("fast", "", true, &FlowPairScore::epe_valid))
                           : Mean(collect("fast", "synthetic", false, &FlowPairScore::epe_valid));
    const double speedup = tvl1_ms / Median(all_of("fast", &FlowPairScore::ms));
    const double cpu_speedup = Median(all_of("tvl1", &FlowPairScore::cpu_ms)) /
                               Median(all_of("fast", &FlowPairScore::cpu_ms));
    // What this report measures: wall clock per pair with tvl1 on OpenCV's threads (all
    // cores) and fast on one, so the bound is by wall clock, not thread for thread.
    md << "\n**Target**: fast >= 40x faster than tvl1 by wall clock (set at 128 px; tvl1 on "
          "OpenCV's threads, fast on one) with an EPE no worse than tvl1's on the rollout "
          "pairs. Measured here at "
       << a.size << " px: " << F(speedup, 1) << "x faster by wall clock (" << F(cpu_speedup, 1)
       << "x less CPU time), EPE ratio " << F(our / ref, 3) << " on the " << basis
       << " pairs (valid pixels) -> " << ((speedup >= 40 && our <= ref) ? "**met**" : "**not met**")
       << ".\n";
  }

  for (const bool rollout_table : {false, true}) {
    if (rollout_table && !have_rollouts) continue;
    md << "\n## " << (rollout_table ? "Rollout pairs, per task" : "Synthetic motions")
       << " (EPE on valid pixels / all pixels)\n\n| " << (rollout_table ? "task" : "motion")
       << " | pairs |";
    for (const auto& m : methods) md << " " << m << " |";
    md << "\n|---|---|";
    for (std::size_t i = 0; i < methods.size(); ++i) md << "---|";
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
      for (const auto& m : methods) {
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
  if (have_rollouts) md << SpeedBandTables(result);
  md << "\nReproduce: `" << command << "` (Release build).\n";

  return md.str();
}

// ---- The per-method summary and its CSV ----------------------------------------------------

std::vector<FlowMethodSummary> SummarizeFlowAccuracy(const FlowAccuracyResult& r) {
  std::vector<FlowMethodSummary> out;
  for (const std::string& m : r.methods) {
    const std::vector<FlowPairScore>& scores = r.scores.at(m);
    std::vector<double> synthetic, rollout_valid, rollout_all, ms, cpu;
    for (std::size_t i = 0; i < r.pairs.size() && i < scores.size(); ++i) {
      const FlowPairScore& s = scores[i];
      if (r.pairs[i].group == "synthetic") {
        synthetic.push_back(s.epe_valid);
      } else {
        rollout_valid.push_back(s.epe_valid);
        rollout_all.push_back(s.epe_all);
      }
      ms.push_back(s.ms);
      cpu.push_back(s.cpu_ms);
    }
    out.push_back({m, r.size, Mean(synthetic), Mean(rollout_valid), Mean(rollout_all), Median(ms),
                   Median(cpu)});
  }
  if (!r.gt.empty()) {
    std::vector<double> ms, cpu;
    for (const FlowPairScore& s : r.gt) {
      ms.push_back(s.ms);
      cpu.push_back(s.cpu_ms);
    }
    out.push_back({"gt", r.size, NAN, 0.0, 0.0, Median(ms), Median(cpu)});
  }
  return out;
}

namespace {
const char kSummaryHeader[] =
    "method,size,synthetic_epe_valid,rollout_epe_valid,rollout_epe_all,wall_ms,cpu_ms";

std::string CsvValue(double v) { return std::isfinite(v) ? F(v, 4) : ""; }
}  // namespace

std::string FlowAccuracySummaryCsv(const std::vector<FlowMethodSummary>& rows) {
  std::ostringstream os;
  os << kSummaryHeader << "\n";
  for (const FlowMethodSummary& s : rows)
    os << s.method << "," << s.size << "," << CsvValue(s.synthetic_epe_valid) << ","
       << CsvValue(s.rollout_epe_valid) << "," << CsvValue(s.rollout_epe_all) << ","
       << CsvValue(s.wall_ms) << "," << CsvValue(s.cpu_ms) << "\n";
  return os.str();
}

std::map<std::string, FlowMethodSummary> ReadFlowAccuracySummary(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(Msg("flow-accuracy summary '", path, "' cannot be read"));
  std::map<std::string, FlowMethodSummary> out;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (n == 1) {
      if (line != kSummaryHeader)
        throw InputError(Msg("flow-accuracy summary '", path, "' line 1: expected the header '",
                             kSummaryHeader, "'"));
      continue;
    }
    if (line.empty()) continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    if (!line.empty() && line.back() == ',') f.push_back("");
    FlowMethodSummary s;
    auto number = [&](const std::string& text) {
      if (text.empty()) return static_cast<double>(NAN);
      std::size_t used = 0;
      double v = NAN;
      try {
        v = std::stod(text, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != text.size() || !std::isfinite(v))
        throw InputError(
            Msg("flow-accuracy summary '", path, "' line ", n, ": '", text, "' is not a number"));
      return v;
    };
    if (f.size() != 7 || f[0].empty())
      throw InputError(Msg("flow-accuracy summary '", path, "' line ", n,
                           ": expected 7 fields, got ", f.size()));
    s.method = f[0];
    const double size = number(f[1]);
    if (!(size >= 1) || size != std::floor(size))
      throw InputError(Msg("flow-accuracy summary '", path, "' line ", n, ": size '", f[1],
                           "' is not a positive whole number"));
    s.size = static_cast<int>(size);
    s.synthetic_epe_valid = number(f[2]);
    s.rollout_epe_valid = number(f[3]);
    s.rollout_epe_all = number(f[4]);
    s.wall_ms = number(f[5]);
    s.cpu_ms = number(f[6]);
    out[s.method] = s;
  }
  if (n == 0) throw InputError(Msg("flow-accuracy summary '", path, "' is empty"));
  return out;
}

std::string FlowAccuracySummaryPath(const std::string& report) {
  return std::filesystem::path(report).replace_extension(".csv").string();
}

}  // namespace mtp::eval
