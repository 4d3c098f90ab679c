// Dataset flow cache (training flows are computed once per dataset and cached on
// disk next to it). Flows of every consecutive frame pair of every episode, computed once per
// dataset and flow method in parallel over episodes, stored beside the dataset in
//   <dataset>.flow.<method>.<16 hex digits of FlowParamsHash>.bin
// and rebuilt when the method, its parameters or the frames change. The API takes plain frame
// sequences so flow/ does not depend on tasks/ (the policy code passes tasks::Dataset frames).
//
// File layout (little-endian): char[8] "MTPFLOW\0", u32 version, u64 params hash, u64 frames
// fingerprint, u32 height, u32 width, u32 episodes, u32 flows per episode [episodes], u32
// length + canonical parameter text, then per episode [T, H, W, 2] int16 flow in units of
// 1/kFlowCacheScale px (0.01 px; +/-327 px range, far beyond the +/-20 px the network sees).
// Written to a temporary file and renamed, so a reader never sees a partial cache.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "flow/estimator.h"

namespace mtp::flow {

constexpr float kFlowCacheScale = 100.0f;  // stored int16 = round(flow_px * scale)
constexpr std::uint32_t kFlowCacheVersion = 1;

// One episode's frames: [frames, height, width, 3] uint8 RGB, contiguous (borrowed).
struct FrameSequence {
  const std::uint8_t* rgb = nullptr;
  int frames = 0;  // T + 1
  int height = 0;
  int width = 0;
  // Frame t as a cv::Mat header over the borrowed data (CV_8UC3).
  cv::Mat frame(int t) const;
};

class FlowCache {
 public:
  FlowCache() = default;
  int episodes() const { return static_cast<int>(flows_.size()); }
  int height() const { return height_; }
  int width() const { return width_; }
  // Flows of episode e (= its frames - 1).
  int flows(int e) const;
  // Flow t (frame t -> t + 1) of episode e, decoded to CV_32FC2 px.
  cv::Mat Flow(int e, int t) const;
  std::uint64_t params_hash() const { return params_hash_; }
  std::uint64_t fingerprint() const { return fingerprint_; }
  const std::string& params() const { return params_; }

 private:
  friend FlowCache ComputeFlowCache(const std::vector<FrameSequence>&, const FlowConfig&, int,
                                    bool);
  friend FlowCache ReadFlowCache(const std::string&);
  friend void WriteFlowCache(const std::string&, const FlowCache&);
  const std::int16_t* data(int e, int t) const;
  int height_ = 0, width_ = 0;
  std::uint64_t params_hash_ = 0, fingerprint_ = 0;
  std::string params_;
  std::vector<std::vector<std::int16_t>> flows_;  // per episode [T, H, W, 2]
};

// The cache file name for the dataset at `dataset_path` and `config`.
std::string FlowCachePath(const std::string& dataset_path, const FlowConfig& config);
// A cheap fingerprint of the frames (shapes and a strided sample of the pixels) so that a
// regenerated dataset with the same name invalidates its cache.
std::uint64_t FramesFingerprint(const std::vector<FrameSequence>& episodes);
// Computes all flows with `threads` workers (one estimator each; episodes handed out in order).
// InputError if the episodes differ in frame size or have no frames. `progress` draws a bar.
FlowCache ComputeFlowCache(const std::vector<FrameSequence>& episodes, const FlowConfig& config,
                           int threads = 2, bool progress = false);
// Atomic write (temporary file + rename). SystemError on I/O failure.
void WriteFlowCache(const std::string& path, const FlowCache& cache);
// Reads a cache file. InputError naming the file if it is missing or unreadable, is not a flow
// cache, has another version, or is truncated.
FlowCache ReadFlowCache(const std::string& path);

// Loads the cache beside `dataset_path` if it exists and matches (params hash, fingerprint,
// episode and flow counts, frame size); otherwise computes it and writes it there. *built (if
// given) says whether it was computed.
FlowCache LoadOrBuildFlowCache(const std::string& dataset_path,
                               const std::vector<FrameSequence>& episodes, const FlowConfig& config,
                               int threads = 2, bool progress = false, bool* built = nullptr);

}  // namespace mtp::flow
