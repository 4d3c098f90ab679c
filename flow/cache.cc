#include "flow/cache.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <fstream>
#include <mutex>
#include <opencv2/core/utility.hpp>
#include <thread>

#include "common/error.h"
#include "common/progress.h"
#include "flow/ring_buffer.h"

namespace mtp::flow {
namespace {

constexpr char kMagic[8] = {'M', 'T', 'P', 'F', 'L', 'O', 'W', '\0'};

template <typename T>
void Put(std::ofstream& out, const T& v) {
  out.write(reinterpret_cast<const char*>(&v), sizeof v);
}
template <typename T>
void Get(std::ifstream& in, T* v, const std::string& path) {
  in.read(reinterpret_cast<char*>(v), sizeof *v);
  if (!in) throw InputError(Msg("flow cache '", path, "' is truncated (header)"));
}

std::uint64_t Fnv(std::uint64_t h, const void* data, std::size_t n) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < n; ++i) {
    h ^= p[i];
    h *= 1099511628211ull;
  }
  return h;
}

}  // namespace

cv::Mat FrameSequence::frame(int t) const {
  MTP_CHECK(t >= 0 && t < frames, "frame ", t, " of ", frames);
  return cv::Mat(height, width, CV_8UC3,
                 const_cast<std::uint8_t*>(rgb) + static_cast<std::size_t>(t) * height * width * 3);
}

int FlowCache::flows(int e) const {
  if (e < 0 || e >= episodes())
    throw InputError(Msg("flow cache episode ", e, " out of range [0, ", episodes(), ")"));
  return static_cast<int>(flows_[e].size() / (static_cast<std::size_t>(height_) * width_ * 2));
}

const std::int16_t* FlowCache::data(int e, int t) const {
  const int n = flows(e);
  if (t < 0 || t >= n)
    throw InputError(Msg("flow cache flow ", t, " of episode ", e, " out of range [0, ", n, ")"));
  return flows_[e].data() + static_cast<std::size_t>(t) * height_ * width_ * 2;
}

cv::Mat FlowCache::Flow(int e, int t) const {
  const std::int16_t* d = data(e, t);
  cv::Mat f(height_, width_, CV_32FC2);
  float* out = f.ptr<float>();
  const float inv = 1.0f / kFlowCacheScale;
  for (std::size_t i = 0; i < static_cast<std::size_t>(height_) * width_ * 2; ++i)
    out[i] = d[i] * inv;
  return f;
}

std::string FlowCachePath(const std::string& dataset_path, const FlowConfig& config) {
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx",
                static_cast<unsigned long long>(FlowParamsHash(config)));
  return dataset_path + ".flow." + config.method + "." + hex + ".bin";
}

std::uint64_t FramesFingerprint(const std::vector<FrameSequence>& episodes) {
  std::uint64_t h = 1469598103934665603ull;
  for (const FrameSequence& s : episodes) {
    if (!s.rgb) throw InputError("flow cache: an episode has no frame data");
    const int shape[3] = {s.frames, s.height, s.width};
    h = Fnv(h, shape, sizeof shape);
    const std::size_t n = static_cast<std::size_t>(s.frames) * s.height * s.width * 3;
    // Every 61st byte (prime stride: it walks through all channels and columns).
    for (std::size_t i = 0; i < n; i += 61) h = Fnv(h, s.rgb + i, 1);
  }
  return h;
}

FlowCache ComputeFlowCache(const std::vector<FrameSequence>& episodes, const FlowConfig& config,
                           int threads, bool progress) {
  config.Validate();
  if (threads < 1) throw InputError(Msg("flow cache threads must be >= 1, got ", threads));
  FlowCache cache;
  cache.params_hash_ = FlowParamsHash(config);
  cache.params_ = CanonicalFlowParams(config);
  long total = 0;
  for (std::size_t e = 0; e < episodes.size(); ++e) {
    const FrameSequence& s = episodes[e];
    if (!s.rgb || s.frames < 1 || s.height < 8 || s.width < 8)
      throw InputError(Msg("flow cache: episode ", e, " has no frames or a bad frame size"));
    if (e == 0) {
      cache.height_ = s.height;
      cache.width_ = s.width;
    } else if (s.height != cache.height_ || s.width != cache.width_) {
      throw InputError(Msg("flow cache: episode ", e, " frames are ", s.width, "x", s.height,
                           ", episode 0 frames are ", cache.width_, "x", cache.height_));
    }
    total += s.frames - 1;
  }
  cache.fingerprint_ = FramesFingerprint(episodes);
  cache.flows_.resize(episodes.size());
  const std::size_t plane = static_cast<std::size_t>(cache.height_) * cache.width_ * 2;
  std::atomic<int> next{0};
  std::atomic<long> done{0};
  std::mutex mu;
  std::exception_ptr error;
  ProgressBar bar("flow " + config.method, total);
  // OpenCV's own thread pool would oversubscribe the cores our workers already fill.
  const int saved_threads = cv::getNumThreads();
  if (threads > 1) cv::setNumThreads(1);
  auto work = [&] {
    try {
      auto est = MakeFlowEstimator(config);
      for (int e; (e = next.fetch_add(1)) < static_cast<int>(episodes.size());) {
        const FrameSequence& s = episodes[e];
        std::vector<std::int16_t>& out = cache.flows_[e];
        out.resize(plane * (s.frames - 1));
        for (int t = 0; t + 1 < s.frames; ++t) {
          const cv::Mat f = est->Compute(s.frame(t), s.frame(t + 1));
          const float* in = f.ptr<float>();
          std::int16_t* dst = out.data() + plane * t;
          for (std::size_t i = 0; i < plane; ++i) {
            const float v = std::clamp(in[i] * kFlowCacheScale, -32767.0f, 32767.0f);
            dst[i] = static_cast<std::int16_t>(std::lround(std::isfinite(v) ? v : 0.0f));
          }
          const long d = ++done;
          if (progress) {
            std::lock_guard<std::mutex> lock(mu);
            bar.Update(d);
          }
        }
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(mu);
      if (!error) error = std::current_exception();
      next = static_cast<int>(episodes.size());  // stop the other workers
    }
  };
  std::vector<std::thread> pool;
  for (int i = 1; i < threads; ++i) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  if (threads > 1) cv::setNumThreads(saved_threads);
  if (error) std::rethrow_exception(error);
  if (progress) bar.Finish();
  return cache;
}

void WriteFlowCache(const std::string& path, const FlowCache& c) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw SystemError(Msg("cannot write '", tmp, "': ", std::strerror(errno)));
    out.write(kMagic, sizeof kMagic);
    Put(out, kFlowCacheVersion);
    Put(out, c.params_hash_);
    Put(out, c.fingerprint_);
    Put(out, static_cast<std::uint32_t>(c.height_));
    Put(out, static_cast<std::uint32_t>(c.width_));
    Put(out, static_cast<std::uint32_t>(c.flows_.size()));
    for (int e = 0; e < c.episodes(); ++e) Put(out, static_cast<std::uint32_t>(c.flows(e)));
    Put(out, static_cast<std::uint32_t>(c.params_.size()));
    out.write(c.params_.data(), c.params_.size());
    for (const auto& f : c.flows_)
      out.write(reinterpret_cast<const char*>(f.data()), f.size() * sizeof(std::int16_t));
    out.flush();
    if (!out) {
      std::remove(tmp.c_str());
      throw SystemError(Msg("writing '", tmp, "' failed: ", std::strerror(errno)));
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(tmp.c_str());
    throw SystemError(Msg("cannot rename '", tmp, "' to '", path, "': ", why));
  }
}

FlowCache ReadFlowCache(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(Msg("cannot read flow cache '", path, "': ", std::strerror(errno)));
  char magic[8] = {};
  in.read(magic, sizeof magic);
  if (!in || std::memcmp(magic, kMagic, sizeof kMagic) != 0)
    throw InputError(Msg("'", path, "' is not a flow cache (bad magic)"));
  std::uint32_t version = 0, h = 0, w = 0, n = 0, len = 0;
  FlowCache c;
  Get(in, &version, path);
  if (version != kFlowCacheVersion)
    throw InputError(
        Msg("flow cache '", path, "' has version ", version, ", expected ", kFlowCacheVersion));
  Get(in, &c.params_hash_, path);
  Get(in, &c.fingerprint_, path);
  Get(in, &h, path);
  Get(in, &w, path);
  Get(in, &n, path);
  if (h < 1 || w < 1 || h > 1 << 14 || w > 1 << 14 || n > 1 << 24)
    throw InputError(
        Msg("flow cache '", path, "' has a bad header (", w, "x", h, ", ", n, " episodes)"));
  c.height_ = static_cast<int>(h);
  c.width_ = static_cast<int>(w);
  std::vector<std::uint32_t> counts(n);
  for (auto& k : counts) {
    Get(in, &k, path);
    if (k > 1 << 20) throw InputError(Msg("flow cache '", path, "' has a bad flow count ", k));
  }
  Get(in, &len, path);
  if (len > 1 << 16) throw InputError(Msg("flow cache '", path, "' has a bad parameter text"));
  c.params_.resize(len);
  in.read(c.params_.data(), len);
  const std::size_t plane = static_cast<std::size_t>(h) * w * 2;
  c.flows_.resize(n);
  for (std::uint32_t e = 0; e < n; ++e) {
    c.flows_[e].resize(plane * counts[e]);
    in.read(reinterpret_cast<char*>(c.flows_[e].data()), c.flows_[e].size() * sizeof(std::int16_t));
    if (!in) throw InputError(Msg("flow cache '", path, "' is truncated (episode ", e, ")"));
  }
  in.peek();
  if (!in.eof()) throw InputError(Msg("flow cache '", path, "' has trailing bytes"));
  return c;
}

FlowCache LoadOrBuildFlowCache(const std::string& dataset_path,
                               const std::vector<FrameSequence>& episodes, const FlowConfig& config,
                               int threads, bool progress, bool* built) {
  const std::string path = FlowCachePath(dataset_path, config);
  if (std::ifstream(path).good()) {
    try {
      FlowCache c = ReadFlowCache(path);
      bool ok = c.params_hash() == FlowParamsHash(config) &&
                c.fingerprint() == FramesFingerprint(episodes) &&
                c.episodes() == static_cast<int>(episodes.size());
      for (int e = 0; ok && e < c.episodes(); ++e)
        ok = c.flows(e) == episodes[e].frames - 1 && c.height() == episodes[e].height &&
             c.width() == episodes[e].width;
      if (ok) {
        if (built) *built = false;
        return c;
      }
    } catch (const InputError&) {
      // A stale or damaged cache is rebuilt below.
    }
  }
  FlowCache c = ComputeFlowCache(episodes, config, threads, progress);
  WriteFlowCache(path, c);
  if (built) *built = true;
  return c;
}

}  // namespace mtp::flow
