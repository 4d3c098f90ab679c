// Where the time and the arithmetic of libtorch work go, per stage and pass: a RecordFunction
// observer that charges every microsecond between two aten events to the innermost running op,
// and every matrix product and convolution its FLOPs (2 per multiply-add, from the op's input and
// output shapes), forward and backward.
//
// Stages are the user scopes the code marks with MTP_STAGE("name") (the networks' encoders,
// U-Net, TempoFormer, the trainer's optimiser and EMA): an op runs in the innermost scope open
// when it starts. A backward op belongs to the stage its forward op ran in (autograd's sequence
// numbers link the two); time between ops (the C++ around them, the autograd engine's own work)
// is "untracked".
#pragma once

#include <ATen/record_function.h>

#include <map>
#include <string>
#include <vector>

// Marks the enclosing block as stage `name` (a string literal) for an OpProfile; costs one
// thread-local check when no profile is running.
#define MTP_STAGE(name) RECORD_USER_SCOPE(name)

namespace mtp::policy {

enum class Pass { kForward, kBackward };

struct StageCost {
  double ms = 0.0;            // wall time charged: a stage's ops and scopes, or an op's self time
  double inclusive_ms = 0.0;  // an op's: from its start to its end, the ops it calls included
  double flop = 0.0;          // FLOPs of its matrix products and convolutions
  int64_t ops = 0;            // aten ops started in it
};

// Observes every RecordFunction event of the process while it lives (at most one at a time).
class OpProfile {
 public:
  // `by_shape`: ops that do arithmetic (OpFlops > 0) are counted per argument shapes too
  // ("aten::convolution [256, 16, 22, 22] [16, 16, 3, 3]").
  explicit OpProfile(bool by_shape = false);
  ~OpProfile();
  OpProfile(const OpProfile&) = delete;
  OpProfile& operator=(const OpProfile&) = delete;

  // Zeroes the counts (e.g. after warm-up steps).
  void Reset();
  // Cost per (stage, pass); ops outside every stage are in stage "other".
  std::map<std::pair<std::string, Pass>, StageCost> Stages() const;
  // Cost per aten op name, its time self time only (nested ops' time is theirs).
  std::map<std::string, StageCost> Ops() const;
  // Wall time between aten events that no op was running (milliseconds).
  double UntrackedMs() const;
};

// FLOPs of one aten op from its inputs (the dispatcher's boxed arguments): aten::mm / addmm /
// bmm / baddbmm (2 m n k per matrix), aten::convolution (2 per multiply-add of the output, whose
// size follows from the input, kernel, stride, padding and dilation) and
// aten::convolution_backward (one forward's FLOPs per gradient it computes: input, weight).
// 0 for every other op, and for these when an argument is not of the expected kind or rank.
double OpFlops(const std::string& name, c10::ArrayRef<const c10::IValue> inputs);

}  // namespace mtp::policy
