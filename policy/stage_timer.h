// Per-stage wall-clock timing of inference (the profiler's data): a policy marks its stages
// (render and flow are marked by the caller) with ScopedStage; nothing is recorded unless a
// StageTimes is attached, so the default path costs one null check per stage.
#pragma once

#include <chrono>
#include <string>
#include <vector>

namespace mtp::policy {

// Intervals of named stages, in microseconds since the StageTimes was created.
class StageTimes {
 public:
  struct Interval {
    std::string stage;
    double begin_us = 0.0, end_us = 0.0;
    int depth = 0;  // nesting level when it began (0 = outermost)
  };
  StageTimes() : origin_(std::chrono::steady_clock::now()) {}
  // Microseconds since construction.
  double NowUs() const {
    return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - origin_)
        .count();
  }
  void Add(std::string stage, double begin_us, double end_us, int depth) {
    intervals_.push_back({std::move(stage), begin_us, end_us, depth});
  }
  const std::vector<Interval>& intervals() const { return intervals_; }
  void Clear() { intervals_.clear(); }
  int depth_ = 0;  // current nesting, maintained by ScopedStage

 private:
  std::chrono::steady_clock::time_point origin_;
  std::vector<Interval> intervals_;
};

// Records [construction, destruction) as `stage` into `times` (no-op when null).
class ScopedStage {
 public:
  ScopedStage(StageTimes* times, const char* stage) : times_(times), stage_(stage) {
    if (times_) {
      depth_ = times_->depth_++;
      begin_ = times_->NowUs();
    }
  }
  ~ScopedStage() {
    if (times_) {
      times_->Add(stage_, begin_, times_->NowUs(), depth_);
      --times_->depth_;
    }
  }
  ScopedStage(const ScopedStage&) = delete;
  ScopedStage& operator=(const ScopedStage&) = delete;

 private:
  StageTimes* times_;
  const char* stage_;
  double begin_ = 0.0;
  int depth_ = 0;
};

}  // namespace mtp::policy
