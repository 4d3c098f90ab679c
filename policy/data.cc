#include "policy/data.h"

#include <ATen/ATen.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <thread>

#include "common/error.h"
#include "flow/cache.h"
#include "policy/flow_input.h"
#include "policy/registry.h"
#include "policy/samplers.h"

namespace mtp::policy {
namespace {

constexpr double kConstantRange = 1e-4;

std::string DatasetName(const tasks::Dataset& d) {
  return d.path.empty() ? std::string("in-memory dataset") : "dataset '" + d.path + "'";
}

// SplitMix64 finaliser: decorrelates the per-step seeds of consecutive steps.
uint64_t Mix(uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

}  // namespace

// ---------------------------------------------------------------------------------------------

MinMaxNormalizer MinMaxNormalizer::Fit(const at::Tensor& states, const at::Tensor& actions,
                                       const std::string& state_scaling) {
  MTP_CHECK(state_scaling == "minmax" || state_scaling == "grouped",
            "unknown state scaling '" + state_scaling + "'");
  MinMaxNormalizer n;
  n.state_min = std::get<0>(states.min(0)).to(at::kFloat).contiguous();
  n.state_max = std::get<0>(states.max(0)).to(at::kFloat).contiguous();
  n.action_min = std::get<0>(actions.min(0)).to(at::kFloat).contiguous();
  n.action_max = std::get<0>(actions.max(0)).to(at::kFloat).contiguous();
  if (state_scaling == "grouped") {
    // Each dimension keeps its centre; its half-span becomes the part's.
    float* lo = n.state_min.data_ptr<float>();
    float* hi = n.state_max.data_ptr<float>();
    for (const tasks::StateGroup& g : tasks::AgentStateGroups(static_cast<int>(states.size(1)))) {
      double span = g.fixed_range;
      if (span <= 0.0)
        for (int i = g.begin; i < g.begin + g.size; ++i)
          span = std::max<double>(span, hi[i] - lo[i]);
      if (span < kConstantRange) continue;  // the whole part is constant
      for (int i = g.begin; i < g.begin + g.size; ++i) {
        const double centre = 0.5 * (static_cast<double>(lo[i]) + hi[i]);
        lo[i] = static_cast<float>(centre - 0.5 * span);
        hi[i] = static_cast<float>(centre + 0.5 * span);
      }
    }
  }
  return n;
}

namespace {
at::Tensor Scale(const at::Tensor& lo, const at::Tensor& hi) {
  auto range = hi - lo;
  return at::where(range < kConstantRange, at::ones_like(range),
                   2.0 / range.clamp_min(kConstantRange));
}
}  // namespace

at::Tensor MinMaxNormalizer::NormalizeState(const at::Tensor& x) const {
  return (x - (state_max + state_min) * 0.5) * Scale(state_min, state_max);
}

at::Tensor MinMaxNormalizer::StateHalfRange() const { return 1.0 / Scale(state_min, state_max); }

at::Tensor MinMaxNormalizer::NormalizeAction(const at::Tensor& x) const {
  return (x - (action_max + action_min) * 0.5) * Scale(action_min, action_max);
}

at::Tensor MinMaxNormalizer::UnnormalizeAction(const at::Tensor& y) const {
  return y / Scale(action_min, action_max) + (action_max + action_min) * 0.5;
}

MinMaxNormalizer MinMaxNormalizer::To(const at::Device& device) const {
  return {state_min.to(device), state_max.to(device), action_min.to(device), action_max.to(device)};
}

void AddStateNoise(const MinMaxNormalizer& n, double sigma, std::uint64_t seed, int64_t step,
                   at::Tensor* state) {
  MTP_CHECK(state && state->size(-1) == n.state_min.numel(), "AddStateNoise: state size");
  constexpr uint64_t kStateNoiseStream = 0x57A7E5ULL;
  at::Generator gen =
      MakeGenerator(Mix(Mix(seed ^ kStateNoiseStream) ^ static_cast<uint64_t>(step)));
  const at::Tensor noise = at::randn(state->sizes(), gen, at::TensorOptions().dtype(at::kFloat));
  *state = *state + noise * (sigma * n.StateHalfRange().to(at::kCPU));
}

// ---------------------------------------------------------------------------------------------

at::Tensor ResizeFrames(const at::Tensor& frames, int size) {
  if (frames.size(-2) == size && frames.size(-1) == size) return frames;
  std::vector<at::Tensor> out;
  const int64_t chunk = 256;  // bounds the float copy's memory
  for (int64_t i = 0; i < frames.size(0); i += chunk) {
    auto part = frames.narrow(0, i, std::min(chunk, frames.size(0) - i)).to(at::kFloat);
    out.push_back(at::adaptive_avg_pool2d(part, {size, size}).round().clamp(0, 255).to(at::kByte));
  }
  return at::cat(out, 0);
}

at::Tensor CentreCrop(const at::Tensor& images, int crop) {
  const int64_t h = images.size(-2), w = images.size(-1);
  MTP_CHECK(crop <= h && crop <= w, "crop ", crop, " larger than image ", h, "x", w);
  return images.narrow(-2, (h - crop) / 2, crop).narrow(-1, (w - crop) / 2, crop);
}

at::Tensor ImagesToFloat(const at::Tensor& images) {
  return images.to(at::kFloat) * (2.0 / 255.0) - 1.0;
}

at::Tensor HwcToChw(const at::Tensor& frames) {
  return frames.dim() == 3 ? frames.permute({2, 0, 1}) : frames.permute({0, 3, 1, 2});
}

// ---------------------------------------------------------------------------------------------

void ResolveDims(const tasks::Dataset& dataset, PolicyConfig* config) {
  const auto& info = dataset.info;
  if (config->action_dim != 0 && config->action_dim != info.action_dim) {
    throw InputError(Msg(DatasetName(dataset), " has action size ", info.action_dim,
                         " but the config expects action_dim ", config->action_dim));
  }
  if (config->state_dim != 0 && config->state_dim != info.state_dim) {
    throw InputError(Msg(DatasetName(dataset), " has state size ", info.state_dim,
                         " but the config expects state_dim ", config->state_dim));
  }
  // The world is the data's: a config that names another (not the default) is an error.
  if (!sim::SameWorld(config->world, sim::WorldConfig{}) &&
      !sim::SameWorld(config->world, info.world)) {
    throw InputError(Msg(DatasetName(dataset), " was made in another world than the config's (",
                         sim::WorldDifference(info.world, config->world), ")"));
  }
  config->action_dim = info.action_dim;
  config->state_dim = info.state_dim;
  config->world = info.world;
}

TrainingData::TrainingData(const tasks::Dataset& dataset, const PolicyConfig& config, bool progress)
    : config_(config), size_(config.obs.image_size), crop_(config.obs.CropSize()) {
  const auto& info = dataset.info;
  const std::string name = DatasetName(dataset);
  const int a_dim = info.action_dim, s_dim = info.state_dim, h = info.height, w = info.width;
  if (a_dim != config.action_dim) {
    throw InputError(Msg(name, " has action size ", a_dim, " but the config expects action_dim ",
                         config.action_dim));
  }
  if (s_dim != config.state_dim) {
    throw InputError(Msg(name, " has state size ", s_dim, " but the config expects state_dim ",
                         config.state_dim));
  }
  if (dataset.episodes.empty()) throw InputError(Msg(name, " has no episodes"));
  if (h < 1 || w < 1) throw InputError(Msg(name, " has image size ", h, "x", w));
  const bool temporal = config.HasTemporalStream();
  const bool gt = temporal && config.optical_flow.ground_truth();
  if (gt) {
    for (const auto& ep : dataset.episodes) {
      if (ep.gt_flow.size() != static_cast<size_t>(ep.num_steps) * h * w * 2) {
        throw InputError(Msg(name, " episode ", ep.episode_id, ": policy ", config.policy,
                             " trains on the renderer's ground-truth flow (optical_flow.method "
                             "gt), which datasets do not store; replay the dataset first "
                             "(mtpbench train and suites do)"));
      }
    }
  }
  int64_t frames = 0, actions = 0;
  for (const auto& ep : dataset.episodes) {
    const std::string where = Msg(name, " episode ", ep.episode_id);
    const int64_t t = ep.num_steps;
    if (t < 1) throw InputError(Msg(where, " has ", t, " steps"));
    if (temporal && static_cast<int64_t>(ep.rgb.size()) != (t + 1) * h * w * 3) {
      throw InputError(Msg(where, " has ", ep.rgb.size() / (3 * h * w), " RGB frames for ", t,
                           " steps; policy ", config.policy, " computes optical flow from all ",
                           t + 1, " frames"));
    }
    if (static_cast<int64_t>(ep.actions.size()) != t * a_dim ||
        static_cast<int64_t>(ep.state.size()) != (t + 1) * s_dim ||
        static_cast<int64_t>(ep.rgb.size()) != (t + 1) * h * w * 3) {
      throw InputError(Msg(where, " has arrays of the wrong size for ", t, " steps"));
    }
    for (int64_t i = 0; i < t * a_dim; ++i) {
      if (!std::isfinite(ep.actions[i])) {
        throw InputError(
            Msg(where, " has a non-finite action at step ", i / a_dim, " dim ", i % a_dim));
      }
    }
    for (int64_t i = 0; i < (t + 1) * s_dim; ++i) {
      if (!std::isfinite(ep.state[i])) {
        throw InputError(
            Msg(where, " has a non-finite state at step ", i / s_dim, " dim ", i % s_dim));
      }
    }
    frame_begin_.push_back(frames);
    action_begin_.push_back(actions);
    length_.push_back(t);
    frames += t + 1;
    actions += t;
  }
  frames_ = at::empty({frames, 3, size_, size_}, at::kByte);
  states_ = at::empty({frames, s_dim}, at::kFloat);
  actions_ = at::empty({actions, a_dim}, at::kFloat);
  for (size_t e = 0; e < dataset.episodes.size(); ++e) {
    const auto& ep = dataset.episodes[e];
    const int64_t t = ep.num_steps;
    auto rgb = at::from_blob(const_cast<uint8_t*>(ep.rgb.data()), {t + 1, h, w, 3}, at::kByte);
    frames_.narrow(0, frame_begin_[e], t + 1)
        .copy_(ResizeFrames(HwcToChw(rgb).contiguous(), size_));
    std::memcpy(states_.data_ptr<float>() + frame_begin_[e] * s_dim, ep.state.data(),
                sizeof(float) * (t + 1) * s_dim);
    std::memcpy(actions_.data_ptr<float>() + action_begin_[e] * a_dim, ep.actions.data(),
                sizeof(float) * t * a_dim);
    for (int i = 0; i < t; ++i) samples_.emplace_back(static_cast<int>(e), i);
  }
  if (gt) {
    for (const auto& ep : dataset.episodes) {
      auto& flows = gt_flows_.emplace_back();
      for (int j = 0; j < ep.num_steps; ++j) {
        const auto f = at::from_blob(
            const_cast<float*>(ep.gt_flow.data()) + static_cast<size_t>(j) * h * w * 2, {h, w, 2},
            at::kFloat);
        flows.push_back(ResizeGroundTruthFlow(f, size_));
      }
    }
  } else if (temporal) {
    // Flows between the frames the network sees (resized), as HWC sequences for flow/.
    std::vector<at::Tensor> hwc;
    std::vector<flow::FrameSequence> sequences;
    for (size_t e = 0; e < length_.size(); ++e) {
      hwc.push_back(
          frames_.narrow(0, frame_begin_[e], length_[e] + 1).permute({0, 2, 3, 1}).contiguous());
      sequences.push_back(
          {hwc.back().data_ptr<uint8_t>(), static_cast<int>(length_[e] + 1), size_, size_});
    }
    const auto estimator = config.optical_flow.EstimatorConfig();
    const int threads = std::max(1u, std::thread::hardware_concurrency());
    flow_cache_ = std::make_shared<const flow::FlowCache>(
        dataset.path.empty() ? flow::ComputeFlowCache(sequences, estimator, threads, progress)
                             : flow::LoadOrBuildFlowCache(Msg(dataset.path, ".", size_, "px"),
                                                          sequences, estimator, threads, progress));
  }
}

MinMaxNormalizer TrainingData::FitNormalizer() const {
  return MinMaxNormalizer::Fit(states_, actions_, config_.obs.state_scaling);
}

Batch TrainingData::MakeBatch(const std::vector<int64_t>& samples,
                              const std::vector<std::pair<int, int>>& crops) const {
  MTP_CHECK(samples.size() == crops.size(), "one crop per sample");
  const int64_t b = static_cast<int64_t>(samples.size());
  const int n_obs = config_.obs.n_obs_steps, horizon = config_.obs.pred_horizon;
  const int a_dim = config_.action_dim, s_dim = config_.state_dim, c = crop_;
  Batch batch;
  batch.rgb = at::empty({b, n_obs, 3, c, c}, at::kByte);
  batch.state = at::empty({b, n_obs, s_dim}, at::kFloat);
  batch.action = at::empty({b, horizon, a_dim}, at::kFloat);
  uint8_t* rgb_out = batch.rgb.data_ptr<uint8_t>();
  float* state_out = batch.state.data_ptr<float>();
  float* action_out = batch.action.data_ptr<float>();
  const uint8_t* frames = frames_.data_ptr<uint8_t>();
  const float* states = states_.data_ptr<float>();
  const float* actions = actions_.data_ptr<float>();
  const int64_t frame_bytes = 3LL * size_ * size_;
  for (int64_t i = 0; i < b; ++i) {
    const auto [e, t] = samples_.at(samples[i]);
    const auto [cy, cx] = crops[i];
    MTP_CHECK(cy >= 0 && cx >= 0 && cy + c <= size_ && cx + c <= size_, "crop out of range");
    for (int k = 0; k < n_obs; ++k) {
      const int64_t f = frame_begin_[e] + std::max(0, t - (n_obs - 1) + k);
      const uint8_t* src = frames + f * frame_bytes;
      uint8_t* dst = rgb_out + ((i * n_obs + k) * 3LL) * c * c;
      for (int ch = 0; ch < 3; ++ch) {
        for (int y = 0; y < c; ++y) {
          std::memcpy(dst + (ch * c + y) * c, src + (ch * size_ + cy + y) * size_ + cx, c);
        }
      }
      std::memcpy(state_out + (i * n_obs + k) * s_dim, states + f * s_dim, sizeof(float) * s_dim);
    }
    const int64_t len = length_[e];
    const float* ep_actions = actions + action_begin_[e] * a_dim;
    for (int j = 0; j < horizon; ++j) {
      const int64_t a = t - (n_obs - 1) + j;
      float* dst = action_out + (i * horizon + j) * a_dim;
      if (a < len) {
        std::memcpy(dst, ep_actions + std::max<int64_t>(a, 0) * a_dim, sizeof(float) * a_dim);
      } else {
        std::fill(dst, dst + a_dim, 0.0f);
        dst[a_dim - 1] = ep_actions[(len - 1) * a_dim + a_dim - 1];
      }
    }
  }
  if (flow_cache_ || !gt_flows_.empty()) {
    const int steps = config_.optical_flow.steps;
    const float clip = static_cast<float>(config_.optical_flow.clip_px), inv = 1.0f / clip;
    batch.flow = at::zeros({b, steps, 2, c, c}, at::kFloat);
    float* flow_out = batch.flow.data_ptr<float>();
    for (int64_t i = 0; i < b; ++i) {
      const auto [e, t] = samples_.at(samples[i]);
      const auto [cy, cx] = crops[i];
      for (int k = 0; k < steps; ++k) {
        const int j = t - steps + k;  // flow j: frame j -> j + 1; before the start: zero
        if (j < 0) continue;
        const cv::Mat f = FlowAt(e, j);
        float* dx = flow_out + ((i * steps + k) * 2LL) * c * c;
        float* dy = dx + c * c;
        for (int y = 0; y < c; ++y) {
          const float* row = f.ptr<float>(cy + y) + 2 * cx;
          for (int x = 0; x < c; ++x) {
            dx[y * c + x] = std::clamp(row[2 * x], -clip, clip) * inv;
            dy[y * c + x] = std::clamp(row[2 * x + 1], -clip, clip) * inv;
          }
        }
      }
    }
  }
  return batch;
}

cv::Mat TrainingData::FlowAt(int e, int j) const {
  return gt_flows_.empty() ? flow_cache_->Flow(e, j) : gt_flows_.at(e).at(j);
}

Batch TrainingData::RandomBatch(uint64_t seed, int64_t step, int batch_size) const {
  std::mt19937_64 rng(Mix(Mix(seed) ^ static_cast<uint64_t>(step)));
  std::uniform_int_distribution<int64_t> pick(0, num_samples() - 1);
  std::uniform_int_distribution<int> offset(0, size_ - crop_);
  std::vector<int64_t> samples(batch_size);
  std::vector<std::pair<int, int>> crops(batch_size);
  for (int i = 0; i < batch_size; ++i) {
    samples[i] = pick(rng);
    const int y = offset(rng);
    crops[i] = {y, offset(rng)};
  }
  return MakeBatch(samples, crops);
}

Batch TrainingData::CentreBatch(const std::vector<int64_t>& samples) const {
  const int off = (size_ - crop_) / 2;
  return MakeBatch(samples, std::vector<std::pair<int, int>>(samples.size(), {off, off}));
}

// ---------------------------------------------------------------------------------------------

BatchLoader::BatchLoader(const TrainingData& data, uint64_t seed, int batch_size,
                         int64_t first_step, int64_t end_step, int prefetch)
    : data_(data),
      seed_(seed),
      batch_size_(batch_size),
      next_step_(first_step),
      end_step_(end_step),
      prefetch_(std::max(1, prefetch)) {
  thread_ = std::thread([this] { Run(); });
}

BatchLoader::~BatchLoader() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void BatchLoader::Run() {
  try {
    for (int64_t step = next_step_; step < end_step_; ++step) {
      {
        std::unique_lock<std::mutex> lock(mu_);
        cv_.wait(lock, [this] { return stop_ || ready_.size() < prefetch_; });
        if (stop_) return;
      }
      Batch batch = data_.RandomBatch(seed_, step, batch_size_);
      {
        std::lock_guard<std::mutex> lock(mu_);
        ready_.push_back(std::move(batch));
      }
      cv_.notify_all();
    }
  } catch (...) {
    std::lock_guard<std::mutex> lock(mu_);
    error_ = std::current_exception();
    cv_.notify_all();
  }
}

Batch BatchLoader::Next() {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait(lock, [this] { return !ready_.empty() || error_; });
  if (ready_.empty() && error_) std::rethrow_exception(error_);
  Batch batch = std::move(ready_.front());
  ready_.pop_front();
  lock.unlock();
  cv_.notify_all();
  return batch;
}

}  // namespace mtp::policy
