#include "bench/eval/rollout.h"

#include <ATen/ATen.h>
#include <ATen/Parallel.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <limits>
#include <memory>

#include "bench/eval/gt_flow.h"
#include "bench/eval/observation.h"
#include "bench/eval/video.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "common/machine.h"
#include "policy/policy.h"
#include "policy/samplers.h"
#include "tasks/env.h"

namespace mtp::eval {

int ResolvedBatch(const EvalSettings& settings) {
  const int batch = settings.batch > 0 ? settings.batch : kMaxDefaultBatch;
  return std::max(1, std::min(batch, settings.episodes));
}

void EvalSettings::Describe(ConfigFields* f) {
  f->Add("episodes", &episodes);
  f->Add("episode_steps", &episode_steps);
  f->Add("batch", &batch);
  f->Add("first_env_seed", &first_env_seed);
  f->Add("threads", &threads);
  f->Add("device", &device);
  f->Add("egl_device", &egl_device);
}

void EvalSettings::Validate() const {
  if (episodes < 1) throw InputError(Msg("eval.episodes must be >= 1, got ", episodes));
  if (episode_steps < 0)
    throw InputError(
        Msg("eval.episode_steps must be >= 0 (0 = 2 x the task's), got ", episode_steps));
  if (batch < 0) throw InputError(Msg("eval.batch must be >= 0 (0 = all episodes), got ", batch));
  if (episodes > kMaxEpisodes)
    throw InputError(Msg("eval.episodes must be <= ", kMaxEpisodes,
                         " (one record holds them all), got ", episodes));
  if (batch > kMaxBatch)
    throw InputError(Msg("eval.batch must be <= ", kMaxBatch,
                         " (each batched episode holds its own world and frames), got ", batch));
  CheckThreads(threads, "eval.threads");
  if (first_env_seed > std::numeric_limits<std::uint64_t>::max() - (episodes - 1))
    throw InputError(Msg("eval.first_env_seed ", first_env_seed, " + ", episodes,
                         " episodes runs past the largest env seed"));
}

int CellResult::successes() const {
  int n = 0;
  for (const auto& e : episodes) n += e.success_once;
  return n;
}

std::uint64_t EpisodeNoiseSeed(std::uint64_t sampling_seed, int episode) {
  // splitmix64 of the seed, combined with the episode index and mixed again.
  auto mix = [](std::uint64_t z) {
    z += 0x9e3779b97f4a7c15ULL;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  };
  return mix(mix(sampling_seed) ^ static_cast<std::uint64_t>(episode));
}

namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace

void CheckBatchMemory(const EvalSettings& settings, const std::string& condition,
                      long available_mb) {
  const int batch = ResolvedBatch(settings);
  const double per_env_mb = condition == "static_distractors" ? 14.0 : 7.0;
  const double need_mb = 350.0 + batch * per_env_mb;
  if (available_mb > 0 && need_mb > available_mb)
    throw InputError(Msg("eval.batch ", batch, " under ", condition, " needs about ",
                         static_cast<long>(need_mb), " MB (", per_env_mb,
                         " MB per environment), this machine has ", available_mb,
                         " MB available: lower the batch"));
}

CellResult RunCell(policy::Policy& policy, const CellSpec& cell, const EvalSettings& settings,
                   const VideoOptions& video, const CellProgress& progress) {
  settings.Validate();
  CheckBatchMemory(settings, cell.condition);
  tasks::EnvConfig env_config;
  env_config.task = cell.task;
  env_config.condition = cell.condition;
  env_config.world = policy.config().world;  // the world its demonstrations were made in
  env_config.Validate();
  if (settings.threads > 0) at::set_num_threads(settings.threads);
  for (int e : video.episodes) {
    if (e < 0 || e >= settings.episodes)
      throw InputError(
          Msg("video episode ", e, " is outside the cell's episodes 0..", settings.episodes - 1));
  }
  if (!video.dir.empty() && !video.episodes.empty()) std::filesystem::create_directories(video.dir);

  const auto t_start = Clock::now();
  CellResult result;
  result.batch = ResolvedBatch(settings);
  // Distractors are render-only bodies re-uploaded per episode, so those envs cannot share a
  // renderer; every other condition draws the same scene with each env's own poses.
  const bool per_env_renderer = cell.condition == "static_distractors";
  sim::RendererConfig rc;
  rc.device = settings.egl_device;
  std::vector<std::unique_ptr<sim::Renderer>> renderers;
  std::vector<std::unique_ptr<tasks::Env>> envs;
  for (int i = 0; i < result.batch; ++i) {
    if (i == 0 || per_env_renderer) renderers.push_back(sim::Renderer::Create(rc));
    envs.push_back(std::make_unique<tasks::Env>(env_config, renderers.back().get()));
  }
  const int max_steps = envs[0]->max_episode_steps();
  result.episode_steps = settings.episode_steps > 0 ? settings.episode_steps : 2 * max_steps;
  const int steps = result.episode_steps;
  const bool gt_flow = policy.needs_gt_flow();
  const long total = static_cast<long>(settings.episodes) * steps;
  long done = 0;
  int successes = 0;
  result.episodes.resize(settings.episodes);

  for (int start = 0; start < settings.episodes; start += result.batch) {
    const int n = std::min(result.batch, settings.episodes - start);
    const auto t_batch = Clock::now();
    policy.Reset(n);
    policy::Generators gens;
    std::vector<policy::Observation> pobs(n);
    std::vector<GtFlowTracker> flow_trackers(n);
    std::vector<tasks::EnvObservation> obs(n);
    std::vector<std::unique_ptr<Mp4Writer>> writers(n);
    for (int b = 0; b < n; ++b) {
      const int i = start + b;
      gens.push_back(policy::MakeGenerator(EpisodeNoiseSeed(cell.sampling_seed, i)));
      EpisodeOutcome& out = result.episodes[i];
      out.index = i;
      out.env_seed = settings.first_env_seed + static_cast<std::uint64_t>(i);
      obs[b] = envs[b]->Reset(out.env_seed, i);
      if (!video.dir.empty() &&
          std::find(video.episodes.begin(), video.episodes.end(), i) != video.episodes.end()) {
        writers[b] = std::make_unique<Mp4Writer>(
            (std::filesystem::path(video.dir) / Msg(video.prefix, "_", i, ".mp4")).string(), 20.0);
      }
    }
    for (int t = 0; t < steps; ++t) {
      for (int b = 0; b < n; ++b) {
        pobs[b].state = StateTensor(obs[b].AgentState());
        if (gt_flow) {
          cv::Mat rgb;
          pobs[b].flow = flow_trackers[b].Observe(*envs[b], &rgb);
          pobs[b].rgb = ImageTensor(rgb);
        } else {
          pobs[b].rgb = ImageTensor(obs[b].rgb);
        }
        if (writers[b]) {
          writers[b]->Write(
              SideBySideFrame(envs[b]->RenderCamera(envs[b]->task().human_camera()), obs[b].rgb));
        }
      }
      const auto t_policy = Clock::now();
      const at::Tensor actions = policy.SelectActions(pobs, gens).to(at::kCPU).to(at::kDouble);
      result.policy_seconds += Seconds(t_policy, Clock::now());
      const int a_dim = envs[0]->action_dim();
      if (actions.dim() != 2 || actions.size(0) != n || actions.size(1) != a_dim) {
        throw InputError(Msg("policy '", policy.config().policy, "' returned actions of shape ",
                             actions.sizes(), ", the task expects [", n, ", ", a_dim, "]"));
      }
      const double* a = actions.contiguous().data_ptr<double>();
      for (int b = 0; b < n; ++b) {
        const Eigen::VectorXd action = Eigen::Map<const Eigen::VectorXd>(a + b * a_dim, a_dim);
        tasks::StepResult r;
        try {
          r = envs[b]->Step(action);
        } catch (const InputError& e) {
          throw InputError(Msg(cell.task, "/", cell.condition, " seed ", cell.sampling_seed,
                               " episode ", start + b, " step ", t + 1,
                               ": policy action: ", e.what()));
        }
        EpisodeOutcome& out = result.episodes[start + b];
        out.normalized_return += r.normalized_reward;
        if (r.success && !out.success_once) {
          out.success_once = true;
          out.first_success_step = t + 1;
          ++successes;
        }
        out.success_at_end = r.success;
        out.steps = t + 1;
        obs[b] = std::move(r.obs);
      }
      done += n;
      if (progress) progress(done, total, successes);
    }
    for (int b = 0; b < n; ++b) {
      if (writers[b]) {
        writers[b]->Write(
            SideBySideFrame(envs[b]->RenderCamera(envs[b]->task().human_camera()), obs[b].rgb));
        writers[b]->Close();
      }
    }
    const double batch_wall = Seconds(t_batch, Clock::now());
    for (int b = 0; b < n; ++b) {
      EpisodeOutcome& out = result.episodes[start + b];
      out.normalized_return /= std::max(1, out.steps);
      out.wall_seconds = batch_wall / n;
    }
    result.chunks += policy.chunks_predicted();
  }
  result.wall_seconds = Seconds(t_start, Clock::now());
  return result;
}

}  // namespace mtp::eval
