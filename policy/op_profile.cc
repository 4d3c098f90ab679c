#include "policy/op_profile.h"

#include <chrono>
#include <deque>
#include <mutex>
#include <string_view>
#include <thread>
#include <unordered_map>

#include "common/error.h"

namespace mtp::policy {
namespace {

using Clock = std::chrono::steady_clock;

// ---------------------------------------------------------------------------------------------
// FLOPs from shapes

// Sizes of tensor argument `i`, or {} when it is not a defined tensor.
std::vector<int64_t> SizesOf(c10::ArrayRef<const c10::IValue> in, size_t i) {
  if (i >= in.size() || !in[i].isTensor() || !in[i].toTensor().defined()) return {};
  return in[i].toTensor().sizes().vec();
}

std::vector<int64_t> IntsOf(c10::ArrayRef<const c10::IValue> in, size_t i) {
  if (i >= in.size() || !in[i].isIntList()) return {};
  return in[i].toIntVector();
}

// 2 m n k for [.., m, k] x [.., k, n], times the batch of a 3-D product.
double MatmulFlops(const std::vector<int64_t>& a, const std::vector<int64_t>& b, size_t rank) {
  if (a.size() != rank || b.size() != rank) return 0.0;
  const double batch = rank == 3 ? static_cast<double>(a[0]) : 1.0;
  return 2.0 * batch * static_cast<double>(a[rank - 2]) * static_cast<double>(a[rank - 1]) *
         static_cast<double>(b[rank - 1]);
}

// Multiply-adds of a convolution x 2, from input [N, C, spatial...], weight [O, C/g, k...] and
// the stride / padding / dilation lists starting at argument `first_list`.
double ConvFlops(c10::ArrayRef<const c10::IValue> in, size_t input, size_t weight,
                 size_t first_list, bool transposed) {
  const auto x = SizesOf(in, input), w = SizesOf(in, weight);
  if (x.size() < 3 || x.size() != w.size()) return 0.0;
  const auto stride = IntsOf(in, first_list), pad = IntsOf(in, first_list + 1),
             dil = IntsOf(in, first_list + 2);
  const size_t dims = x.size() - 2;
  auto at = [](const std::vector<int64_t>& v, size_t d) -> int64_t {
    return v.empty() ? 1 : v[std::min(d, v.size() - 1)];
  };
  // Per output element: C/g x prod(k) multiply-adds (transposed: per input element, O/g x k).
  double macs = static_cast<double>(x[0]) * static_cast<double>(transposed ? x[1] : w[0]);
  macs *= static_cast<double>(w[1]);
  for (size_t d = 0; d < dims; ++d) {
    const int64_t k = w[2 + d], n = x[2 + d];
    const int64_t p = pad.empty() ? 0 : at(pad, d);
    const int64_t out = transposed ? n : (n + 2 * p - at(dil, d) * (k - 1) - 1) / at(stride, d) + 1;
    macs *= static_cast<double>(k) * static_cast<double>(std::max<int64_t>(out, 0));
  }
  return 2.0 * macs;
}

// ---------------------------------------------------------------------------------------------
// The observer: names interned once, so an event costs a clock read, a hash of its name and a few
// vector updates.

struct Frame {
  int name = 0;   // interned op or scope name
  int stage = 0;  // interned stage name
  Pass pass = Pass::kForward;
  bool scope = false;  // a user scope (a stage mark), not an op
  double flop = 0.0;
  Clock::time_point start;
};

struct Shared {
  std::mutex mu;
  std::deque<std::string> names;                  // id -> name
  std::unordered_map<std::string_view, int> ids;  // name -> id (views into `names`)
  std::vector<StageCost> stage_cost[2];           // [pass][stage id]
  std::vector<StageCost> op_cost;                 // [op id], self time
  std::unordered_map<int64_t, int> seq_stage;     // forward op sequence nr -> its stage
  double untracked_ms = 0.0;
  std::thread::id owner;
  uint64_t generation = 0;
  bool active = false, by_shape = false;
  int other = 0, other_threads = 0;  // ids of the stages of ops outside every scope
  at::CallbackHandle handle = 0;

  int Intern(std::string_view name) {
    const auto it = ids.find(name);
    if (it != ids.end()) return it->second;
    names.emplace_back(name);
    const int id = static_cast<int>(names.size()) - 1;
    ids.emplace(names.back(), id);
    return id;
  }
  StageCost& Stage(int id, Pass pass) {
    auto& v = stage_cost[pass == Pass::kForward ? 0 : 1];
    if (static_cast<size_t>(id) >= v.size()) v.resize(id + 1);
    return v[id];
  }
  StageCost& Op(int id) {
    if (static_cast<size_t>(id) >= op_cost.size()) op_cost.resize(id + 1);
    return op_cost[id];
  }
  void Clear() {
    for (auto& v : stage_cost) v.clear();
    op_cost.clear();
    untracked_ms = 0.0;
    ++generation;
  }
};

Shared& State() {
  static Shared s;
  return s;
}

struct ThreadState {
  std::vector<Frame> stack;
  Clock::time_point last;
  uint64_t generation = 0;
};
thread_local ThreadState tls;

// Charges the time since this thread's previous event to its innermost frame (caller holds mu).
void Charge(Shared& s) {
  const auto now = Clock::now();
  if (tls.generation != s.generation) {
    tls.stack.clear();
    tls.generation = s.generation;
  } else {
    const double ms = std::chrono::duration<double, std::milli>(now - tls.last).count();
    if (!tls.stack.empty()) {
      const Frame& f = tls.stack.back();
      s.Stage(f.stage, f.pass).ms += ms;
      if (!f.scope) s.Op(f.name).ms += ms;
    } else if (std::this_thread::get_id() == s.owner) {
      s.untracked_ms += ms;
    }
  }
  tls.last = now;
}

// "name [a, b] [c, d]": an op's name with the sizes of its first three tensor arguments.
std::string WithShapes(std::string_view name, c10::ArrayRef<const c10::IValue> in) {
  std::string out(name);
  int shown = 0;
  for (size_t i = 0; i < in.size() && shown < 3; ++i) {
    if (!in[i].isTensor() || !in[i].toTensor().defined()) continue;
    out += " " + c10::str(in[i].toTensor().sizes());
    ++shown;
  }
  return out;
}

// OpFlops on the op's name as RecordFunction holds it (no string built per op).
double FlopsOf(std::string_view name, c10::ArrayRef<const c10::IValue> in) {
  if (name == "aten::mm") return MatmulFlops(SizesOf(in, 0), SizesOf(in, 1), 2);
  if (name == "aten::addmm") return MatmulFlops(SizesOf(in, 1), SizesOf(in, 2), 2);
  if (name == "aten::bmm") return MatmulFlops(SizesOf(in, 0), SizesOf(in, 1), 3);
  if (name == "aten::baddbmm") return MatmulFlops(SizesOf(in, 1), SizesOf(in, 2), 3);
  // convolution(input, weight, bias, stride, padding, dilation, transposed, output_padding, g)
  if (name == "aten::convolution") {
    const bool transposed = in.size() > 6 && in[6].isBool() && in[6].toBool();
    return ConvFlops(in, 0, 1, 3, transposed);
  }
  // convolution_backward(grad_output, input, weight, bias_sizes, stride, padding, dilation,
  //                      transposed, output_padding, groups, output_mask)
  if (name == "aten::convolution_backward") {
    const bool transposed = in.size() > 7 && in[7].isBool() && in[7].toBool();
    const double forward = ConvFlops(in, 1, 2, 4, transposed);
    if (in.size() <= 10 || !in[10].isBoolList()) return 0.0;
    const auto mask = in[10].toBoolList();
    return forward * ((mask.size() > 0 && mask.get(0)) + (mask.size() > 1 && mask.get(1)));
  }
  return 0.0;
}

std::unique_ptr<at::ObserverContext> OnStart(const at::RecordFunction& fn) {
  Shared& s = State();
  std::lock_guard<std::mutex> lock(s.mu);
  if (!s.active) return nullptr;
  Charge(s);
  Frame f;
  if (!tls.stack.empty()) {
    f.stage = tls.stack.back().stage;
    f.pass = tls.stack.back().pass;
  } else {
    f.stage = std::this_thread::get_id() == s.owner ? s.other : s.other_threads;
  }
  const std::string_view name = fn.name();
  f.name = s.Intern(name);
  if (fn.scope() == at::RecordScope::USER_SCOPE) {
    f.stage = f.name;
    f.scope = true;
  } else if (fn.scope() == at::RecordScope::BACKWARD_FUNCTION) {
    const auto it = s.seq_stage.find(fn.seqNr());
    f.stage = it == s.seq_stage.end() ? s.other : it->second;
    if (it != s.seq_stage.end()) s.seq_stage.erase(it);  // one backward node per forward op
    f.pass = Pass::kBackward;
  } else if (f.pass == Pass::kForward && fn.seqNr() >= 0) {
    s.seq_stage[fn.seqNr()] = f.stage;
  }
  if (!f.scope) {
    ++s.Stage(f.stage, f.pass).ops;
    f.flop = FlopsOf(name, fn.inputs());
    if (s.by_shape && f.flop > 0.0) f.name = s.Intern(WithShapes(name, fn.inputs()));
    ++s.Op(f.name).ops;
  }
  f.start = tls.last;
  tls.stack.push_back(f);
  return nullptr;
}

void OnEnd(const at::RecordFunction& /*fn*/, at::ObserverContext* /*ctx*/) {
  Shared& s = State();
  std::lock_guard<std::mutex> lock(s.mu);
  if (!s.active || tls.generation != s.generation || tls.stack.empty()) return;
  Charge(s);
  const Frame& f = tls.stack.back();
  if (!f.scope) {
    s.Op(f.name).inclusive_ms +=
        std::chrono::duration<double, std::milli>(tls.last - f.start).count();
  }
  if (f.flop > 0.0) {
    s.Stage(f.stage, f.pass).flop += f.flop;
    s.Op(f.name).flop += f.flop;
  }
  tls.stack.pop_back();
}

}  // namespace

double OpFlops(const std::string& name, c10::ArrayRef<const c10::IValue> in) {
  return FlopsOf(name, in);
}

OpProfile::OpProfile(bool by_shape) {
  Shared& s = State();
  std::lock_guard<std::mutex> lock(s.mu);
  MTP_CHECK(!s.active, "one OpProfile at a time");
  s.active = true;
  s.by_shape = by_shape;
  s.owner = std::this_thread::get_id();
  s.seq_stage.clear();
  s.other = s.Intern("other");
  s.other_threads = s.Intern("other threads");
  s.Clear();
  s.handle = at::addGlobalCallback(at::RecordFunctionCallback(&OnStart, &OnEnd).needsInputs(true));
}

OpProfile::~OpProfile() {
  Shared& s = State();
  at::removeCallback(s.handle);
  std::lock_guard<std::mutex> lock(s.mu);
  s.active = false;
}

void OpProfile::Reset() {
  Shared& s = State();
  std::lock_guard<std::mutex> lock(s.mu);
  s.Clear();
}

std::map<std::pair<std::string, Pass>, StageCost> OpProfile::Stages() const {
  Shared& s = State();
  std::lock_guard<std::mutex> lock(s.mu);
  std::map<std::pair<std::string, Pass>, StageCost> out;
  for (const Pass pass : {Pass::kForward, Pass::kBackward}) {
    const auto& v = s.stage_cost[pass == Pass::kForward ? 0 : 1];
    for (size_t id = 0; id < v.size(); ++id) {
      if (v[id].ops > 0 || v[id].ms > 0.0) out[{s.names[id], pass}] = v[id];
    }
  }
  return out;
}

std::map<std::string, StageCost> OpProfile::Ops() const {
  Shared& s = State();
  std::lock_guard<std::mutex> lock(s.mu);
  std::map<std::string, StageCost> out;
  for (size_t id = 0; id < s.op_cost.size(); ++id) {
    if (s.op_cost[id].ops > 0) out[s.names[id]] = s.op_cost[id];
  }
  return out;
}

double OpProfile::UntrackedMs() const {
  Shared& s = State();
  std::lock_guard<std::mutex> lock(s.mu);
  return s.untracked_ms;
}

}  // namespace mtp::policy
