// Training data and normalisation: per-dimension min-max statistics, the (observation window,
// action chunk) samples of a demonstration dataset, and a background batch loader.
#pragma once

#include <ATen/core/Tensor.h>

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <thread>
#include <vector>

#include "policy/config.h"
#include "tasks/dataset.h"

namespace mtp::flow {
class FlowCache;
}

namespace mtp::policy {

// Per-dimension min-max normalisation to [-1, 1]: y = (x - (max + min) / 2) * 2 / (max - min);
// a constant dimension (max - min < 1e-4) is only centred (scale 1), so it maps to 0 and stays
// finite. The statistics travel inside the checkpoint.
struct MinMaxNormalizer {
  at::Tensor state_min, state_max, action_min, action_max;  // [S], [S], [A], [A] float

  // Statistics over the rows of states [N, S] and actions [M, A]. `state_scaling`
  // (ObsConfig::state_scaling): "minmax" stretches every state dimension's own range to [-1, 1];
  // "grouped" centres each dimension on its own range but scales all dimensions of one part of
  // the agent state (tasks::AgentStateGroups) by that part's widest range, or by the part's
  // physical span where it has one (a quaternion component: 2), so a dimension that barely
  // moves (the reset noise of a joint, the constant TCP orientation under pd_ee_delta_pos) stays
  // small instead of becoming a full-scale episode identifier. A state of another length has
  // no known parts and is scaled per dimension. Actions are always per dimension.
  static MinMaxNormalizer Fit(const at::Tensor& states, const at::Tensor& actions,
                              const std::string& state_scaling = "minmax");
  at::Tensor NormalizeState(const at::Tensor& x) const;
  // Raw state units per normalised unit, per dimension ([S]).
  at::Tensor StateHalfRange() const;
  at::Tensor NormalizeAction(const at::Tensor& x) const;
  at::Tensor UnnormalizeAction(const at::Tensor& y) const;
  // A copy with every tensor on `device`.
  MinMaxNormalizer To(const at::Device& device) const;
  bool defined() const { return state_min.defined(); }
};

// One training batch, raw (un-normalised) values. Images are already cropped.
struct Batch {
  at::Tensor rgb;     // [B, n_obs, 3, crop, crop] uint8
  at::Tensor state;   // [B, n_obs, S] float
  at::Tensor action;  // [B, pred_horizon, A] float
  // Policies with a temporal stream (PolicyConfig::HasTemporalStream): [B, T, 2, crop, crop]
  // float network input, the T flows ending at the current frame (flow j: frame j -> j + 1,
  // j = t-T .. t-1; zero before the episode start), cropped like rgb. Undefined otherwise.
  at::Tensor flow;
};

// Image helpers shared by training and evaluation so both see identical pixels.
// uint8 [N, C, H, W] -> uint8 [N, C, size, size] with an area filter (exact for integer factors).
at::Tensor ResizeFrames(const at::Tensor& frames, int size);
// The centred crop x crop square of [..., H, W].
at::Tensor CentreCrop(const at::Tensor& images, int crop);
// uint8 -> float in [-1, 1] (rgb / 255 mapped linearly).
at::Tensor ImagesToFloat(const at::Tensor& images);
// An HWC uint8 frame [H, W, 3] (or [N, H, W, 3]) -> CHW [3, H, W] ([N, 3, H, W]).
at::Tensor HwcToChw(const at::Tensor& frames);

// Replaces `state` ([..., S], raw units) by a copy with N(0, sigma) noise, in normalised units of
// `n`, added to every value (train.state_noise; the batch's own tensor is left as it was), drawn
// from a generator seeded by (seed, step) only, so a resumed run draws the same noise; the stream
// is apart from the batch sampler's.
void AddStateNoise(const MinMaxNormalizer& n, double sigma, std::uint64_t seed, int64_t step,
                   at::Tensor* state);

// Fills action_dim / state_dim of `config` from the dataset where they are 0, and throws
// InputError naming the dataset when a configured size differs from the dataset's.
void ResolveDims(const tasks::Dataset& dataset, PolicyConfig* config);

// The dataset resized to obs.image_size and indexed as samples: one sample per (episode, t) with
// t the current step, t in [0, T). The observation window is steps t-n_obs+1..t (steps before 0
// repeat step 0); the action chunk is actions t-n_obs+1 .. t-n_obs+pred_horizon (indices before
// 0 repeat action 0, as Diffusion Policy's sampler does; indices past the end are padded with a
// zero arm delta and the episode's last gripper command).
// For policies with a temporal stream the optical flows of the resized frames come from the
// dataset's flow cache (flow::LoadOrBuildFlowCache beside the dataset file, as
// <dataset>.<image_size>px.flow.<method>.<hash>.bin; built on first use in parallel, rebuilt when
// the flow parameters or frames differ; in-memory datasets compute them without a file); with
// optical_flow.method gt from every episode's `gt_flow` (the renderer's exact flow, filled by
// eval::AttachGroundTruthFlow), resized to image_size as inference resizes it.
class TrainingData {
 public:
  // Validates sizes and finiteness (InputError naming the dataset, episode and step).
  // `progress` draws a bar while a flow cache is built.
  TrainingData(const tasks::Dataset& dataset, const PolicyConfig& config, bool progress = false);

  int64_t num_samples() const { return static_cast<int64_t>(samples_.size()); }
  const PolicyConfig& config() const { return config_; }
  // Min-max statistics over every state row and every action of the dataset, the state scaled
  // as obs.state_scaling says.
  MinMaxNormalizer FitNormalizer() const;
  // The batch of the given samples, each cropped at its (y, x) offset.
  Batch MakeBatch(const std::vector<int64_t>& samples,
                  const std::vector<std::pair<int, int>>& crops) const;
  // The training batch of `step`: samples and crop offsets drawn uniformly from a generator
  // seeded by (seed, step) only, so any step's batch can be rebuilt exactly on resume.
  Batch RandomBatch(uint64_t seed, int64_t step, int batch_size) const;
  // Centre-cropped batch (evaluation view) of the given samples.
  Batch CentreBatch(const std::vector<int64_t>& samples) const;

 private:
  PolicyConfig config_;
  int size_ = 0, crop_ = 0;
  at::Tensor frames_;   // [F, 3, size, size] uint8, all episodes back to back
  at::Tensor states_;   // [F, S] float
  at::Tensor actions_;  // [M, A] float
  std::vector<int64_t> frame_begin_, action_begin_, length_;
  std::vector<std::pair<int, int>> samples_;           // (episode, t)
  std::shared_ptr<const flow::FlowCache> flow_cache_;  // estimated flow (temporal stream)
  std::vector<std::vector<cv::Mat>> gt_flows_;  // per episode, CV_32FC2 px at size (method gt)
  // Flow j (frame j -> j + 1) of episode e at image_size, px.
  cv::Mat FlowAt(int e, int j) const;
};

// Prepares the batches of steps first_step, first_step+1, ... on a background thread (at most
// `prefetch` ahead) while the caller trains on the current one.
class BatchLoader {
 public:
  BatchLoader(const TrainingData& data, uint64_t seed, int batch_size, int64_t first_step,
              int64_t end_step, int prefetch = 2);
  ~BatchLoader();
  BatchLoader(const BatchLoader&) = delete;
  BatchLoader& operator=(const BatchLoader&) = delete;
  // The next batch in step order (blocks until it is ready).
  Batch Next();

 private:
  void Run();
  const TrainingData& data_;
  uint64_t seed_;
  int batch_size_;
  int64_t next_step_, end_step_;
  size_t prefetch_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Batch> ready_;
  bool stop_ = false;
  std::exception_ptr error_;
  std::thread thread_;
};

}  // namespace mtp::policy
