#include "policy/checkpoint.h"

#include <c10/util/string_utils.h>
#include <torch/optim/adamw.h>
#include <torch/optim/optimizer.h>
#include <torch/serialize/input-archive.h>
#include <torch/serialize/output-archive.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>

#include "common/config_fields.h"
#include "common/error.h"
#include "common/files.h"
#include "common/zip_check.h"
#include "policy/policy.h"
#include "policy/registry.h"
#include "policy/torchscript/torchscript_policy.h"

namespace mtp::policy {
namespace {

using torch::serialize::InputArchive;
using torch::serialize::OutputArchive;

void WriteNormalizer(OutputArchive& archive, const MinMaxNormalizer& n) {
  archive.write("state_min", n.state_min.to(at::kCPU));
  archive.write("state_max", n.state_max.to(at::kCPU));
  archive.write("action_min", n.action_min.to(at::kCPU));
  archive.write("action_max", n.action_max.to(at::kCPU));
}

MinMaxNormalizer ReadNormalizer(InputArchive& archive) {
  MinMaxNormalizer n;
  archive.read("state_min", n.state_min);
  archive.read("state_max", n.state_max);
  archive.read("action_min", n.action_min);
  archive.read("action_max", n.action_max);
  return n;
}

// The optimiser's per-parameter state (AdamW: step, moments), keyed by the parameter's index in
// the optimiser's groups. torch::optim's own serialisation keys it by the parameters' memory
// addresses, so two identical trainings wrote different bytes (and records that name a
// checkpoint by its hash never matched a retrained one).
void WriteOptimizerState(OutputArchive& archive, torch::optim::Optimizer& optimizer) {
  auto& state = optimizer.state();
  int64_t index = 0;
  for (auto& group : optimizer.param_groups()) {
    for (auto& p : group.params()) {
      const std::string key = std::to_string(index++);
      const auto it = state.find(c10::guts::to_string(p.unsafeGetTensorImpl()));
      if (it == state.end()) continue;
      const auto* s = dynamic_cast<const torch::optim::AdamWParamState*>(it->second.get());
      MTP_CHECK(s != nullptr, "checkpoints save AdamW optimiser state only");
      OutputArchive sub(archive.compilation_unit());
      sub.write("step", c10::IValue(s->step()));
      sub.write("exp_avg", s->exp_avg().to(at::kCPU));
      sub.write("exp_avg_sq", s->exp_avg_sq().to(at::kCPU));
      if (s->max_exp_avg_sq().defined())
        sub.write("max_exp_avg_sq", s->max_exp_avg_sq().to(at::kCPU));
      archive.write(key, sub);
    }
  }
}

// One stored per-parameter AdamW state.
struct StoredAdamState {
  int64_t step = 0;
  at::Tensor exp_avg, exp_avg_sq, max_exp_avg_sq;
};

bool ReadStoredAdamState(InputArchive& archive, int64_t index, StoredAdamState* out) {
  InputArchive sub;
  if (!archive.try_read(std::to_string(index), sub)) return false;
  c10::IValue step;
  sub.read("step", step);
  out->step = step.toInt();
  // A fresh tensor per read: InputArchive::read into a defined tensor rebinds that tensor.
  at::Tensor exp_avg, exp_avg_sq, max_exp_avg_sq;
  sub.read("exp_avg", exp_avg);
  sub.read("exp_avg_sq", exp_avg_sq);
  out->exp_avg = exp_avg;
  out->exp_avg_sq = exp_avg_sq;
  if (sub.try_read("max_exp_avg_sq", max_exp_avg_sq)) out->max_exp_avg_sq = max_exp_avg_sq;
  return true;
}

// A state written per parameter tensor (before the trainer's flat buffers) as the state of the
// one flat parameter `flat`: the moments concatenated in parameter order (the flat buffer's
// order), zeros for a parameter that had no state yet, the step of the stored states (they all
// stepped together).
StoredAdamState ConcatenatedAdamState(InputArchive& archive, const at::Tensor& flat) {
  StoredAdamState s, part;
  std::vector<at::Tensor> m, v;
  int64_t numel = 0;
  for (int64_t i = 0; ReadStoredAdamState(archive, i, &part); ++i) {
    s.step = std::max(s.step, part.step);
    m.push_back(part.exp_avg.reshape({-1}));
    v.push_back(part.exp_avg_sq.reshape({-1}));
    numel += part.exp_avg.numel();
  }
  if (numel != flat.numel())
    throw InputError(Msg("the stored per-parameter optimiser state holds ", numel,
                         " values, the parameters ", flat.numel()));
  s.exp_avg = at::cat(m).to(flat.device());
  s.exp_avg_sq = at::cat(v).to(flat.device());
  return s;
}

void ReadOptimizerState(InputArchive& archive, torch::optim::Optimizer& optimizer) {
  auto& state = optimizer.state();
  state.clear();
  std::vector<at::Tensor> params;
  for (auto& group : optimizer.param_groups())
    for (auto& p : group.params()) params.push_back(p);
  StoredAdamState first;
  const bool any = ReadStoredAdamState(archive, 0, &first);
  // The trainer's one flat parameter and a file of per-parameter states: concatenate them.
  const bool per_parameter_file =
      any && params.size() == 1 && !first.exp_avg.sizes().equals(params[0].sizes());
  for (size_t index = 0; index < params.size(); ++index) {
    const at::Tensor& p = params[index];
    StoredAdamState stored;
    if (per_parameter_file) {
      stored = ConcatenatedAdamState(archive, p);
    } else if (!ReadStoredAdamState(archive, static_cast<int64_t>(index), &stored)) {
      continue;
    }
    if (!stored.exp_avg.sizes().equals(p.sizes()) || !stored.exp_avg_sq.sizes().equals(p.sizes()))
      throw InputError(Msg("optimiser state ", index, " has shape ", stored.exp_avg.sizes(),
                           ", its parameter ", p.sizes()));
    auto s = std::make_unique<torch::optim::AdamWParamState>();
    s->step(stored.step);
    s->exp_avg(stored.exp_avg.to(p.device()));
    s->exp_avg_sq(stored.exp_avg_sq.to(p.device()));
    if (stored.max_exp_avg_sq.defined()) s->max_exp_avg_sq(stored.max_exp_avg_sq.to(p.device()));
    state[c10::guts::to_string(p.unsafeGetTensorImpl())] = std::move(s);
  }
}

// Opens the archive and parses its metadata, turning every library error into one InputError.
// `verify`: every entry's CRC is checked first (before weights are used; reading only the
// metadata, as planning does for every stored checkpoint, skips the full read).
CheckpointMeta OpenArchive(const std::string& path, InputArchive* archive, bool verify) {
  if (!std::filesystem::exists(path)) {
    throw InputError(Msg("checkpoint '", path, "' does not exist"));
  }
  if (verify) VerifyZipArchive(path, Msg("checkpoint '", path, "'"));
  CheckpointMeta meta;
  std::string config_text;
  try {
    archive->load_from(path);
    c10::IValue version, text, step, seed;
    archive->read("format_version", version);
    if (version.toInt() != kCheckpointFormatVersion) {
      throw InputError(Msg("checkpoint '", path, "' has format version ", version.toInt(),
                           ", this build reads version ", kCheckpointFormatVersion));
    }
    archive->read("config_yaml", text);
    archive->read("step", step);
    archive->read("data_seed", seed);
    config_text = text.toStringRef();
    meta.step = step.toInt();
    meta.data_seed = static_cast<uint64_t>(seed.toInt());
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    std::string what = e.what();
    what = what.substr(0, what.find('\n'));
    throw InputError(Msg("checkpoint '", path, "' is corrupt or truncated (", what, ")"));
  }
  meta.config = ReadStoredConfig(config_text, Msg("checkpoint '", path, "'"));
  return meta;
}

void LoadModule(InputArchive& archive, const std::string& key, torch::nn::Module& module,
                const std::string& path) {
  try {
    InputArchive sub;
    archive.read(key, sub);
    module.load(sub);
  } catch (const std::exception& e) {
    std::string what = e.what();
    what = what.substr(0, what.find('\n'));
    throw InputError(Msg("checkpoint '", path, "': cannot load '", key, "' (", what, ")"));
  }
}

}  // namespace

void SaveCheckpoint(const std::string& path, const CheckpointMeta& meta, Policy& policy,
                    Policy* ema, torch::optim::Optimizer* optimizer, at::Generator* generator) {
  OutputArchive archive;
  archive.write("format_version", c10::IValue(kCheckpointFormatVersion));
  archive.write("config_yaml", c10::IValue(StoredConfigText(meta.config)));
  archive.write("step", c10::IValue(meta.step));
  archive.write("data_seed", c10::IValue(static_cast<int64_t>(meta.data_seed)));
  OutputArchive model(archive.compilation_unit());
  policy.network().save(model);
  archive.write("model", model);
  if (ema) {
    OutputArchive ema_archive(archive.compilation_unit());
    ema->network().save(ema_archive);
    archive.write("ema", ema_archive);
  }
  if (optimizer) {
    OutputArchive opt(archive.compilation_unit());
    WriteOptimizerState(opt, *optimizer);
    archive.write("optimizer_state", opt);
  }
  OutputArchive norm(archive.compilation_unit());
  WriteNormalizer(norm, policy.normalizer());
  archive.write("normalizer", norm);
  if (generator) archive.write("torch_generator_state", generator->get_state());
  RemoveStaleTemps(path);
  const std::string tmp = TempPathFor(path);
  std::error_code ec;
  try {
    // Through a stream, so that the archive's inner folder name is the same ("archive") whatever
    // the file is called: equal weights give equal bytes, and equal content hashes, under any
    // name or temporary.
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(std::strerror(errno));
    archive.save_to(out);
    out.close();
    if (!out) throw std::runtime_error("write failed");
  } catch (const std::exception& e) {
    std::filesystem::remove(tmp, ec);
    std::string what = e.what();
    throw SystemError(
        Msg("cannot write checkpoint '", path, "': ", what.substr(0, what.find('\n'))));
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    const std::string why = ec.message();
    std::filesystem::remove(tmp, ec);
    throw SystemError(Msg("cannot rename '", tmp, "' to '", path, "': ", why));
  }
}

CheckpointMeta ReadCheckpointMeta(const std::string& path) {
  if (IsTorchScriptSpec(path)) return TorchScriptMeta(path);
  InputArchive archive;
  return OpenArchive(path, &archive, /*verify=*/false);
}

CheckpointMeta RestoreCheckpoint(const std::string& path, Policy& policy, Policy* ema,
                                 torch::optim::Optimizer* optimizer, at::Generator* generator) {
  InputArchive archive;
  CheckpointMeta meta = OpenArchive(path, &archive, /*verify=*/true);
  CheckConfigCompatible(meta.config, policy.config(), path);
  LoadModule(archive, "model", policy.network(), path);
  if (ema) LoadModule(archive, "ema", ema->network(), path);
  try {
    InputArchive norm;
    archive.read("normalizer", norm);
    const auto n = ReadNormalizer(norm);
    policy.set_normalizer(n);
    if (ema) ema->set_normalizer(n);
    if (optimizer) {
      InputArchive opt;
      if (archive.try_read("optimizer_state", opt)) {
        ReadOptimizerState(opt, *optimizer);
      } else {  // written before the state was saved in parameter order
        archive.read("optimizer", opt);
        optimizer->load(opt);
      }
    }
    if (generator) {
      at::Tensor state;
      archive.read("torch_generator_state", state);
      generator->set_state(state);
    }
  } catch (const std::exception& e) {
    std::string what = e.what();
    what = what.substr(0, what.find('\n'));
    throw InputError(Msg("checkpoint '", path, "' is incomplete (", what, ")"));
  }
  return meta;
}

void RestoreOptimizerState(const std::string& path, torch::optim::Optimizer* optimizer) {
  InputArchive archive;
  OpenArchive(path, &archive, /*verify=*/false);  // verified by RestoreCheckpoint
  try {
    InputArchive opt;
    if (!archive.try_read("optimizer_state", opt))
      throw InputError("no optimizer_state (written by an older build: train it again)");
    ReadOptimizerState(opt, *optimizer);
  } catch (const std::exception& e) {
    std::string what = e.what();
    what = what.substr(0, what.find('\n'));
    throw InputError(Msg("checkpoint '", path, "': cannot restore the optimiser (", what, ")"));
  }
}

std::unique_ptr<Policy> LoadPolicy(const std::string& path, const at::Device& device,
                                   bool use_ema) {
  if (IsTorchScriptSpec(path)) return LoadTorchScriptPolicy(path, device);
  InputArchive archive;
  CheckpointMeta meta = OpenArchive(path, &archive, /*verify=*/true);
  auto policy = MakePolicy(meta.config, device);
  LoadModule(archive, use_ema ? "ema" : "model", policy->network(), path);
  try {
    InputArchive norm;
    archive.read("normalizer", norm);
    policy->set_normalizer(ReadNormalizer(norm));
  } catch (const std::exception& e) {
    std::string what = e.what();
    what = what.substr(0, what.find('\n'));
    throw InputError(Msg("checkpoint '", path, "' has no normaliser (", what, ")"));
  }
  return policy;
}

void CheckConfigCompatible(const PolicyConfig& stored, const PolicyConfig& requested,
                           const std::string& path) {
  const auto a = FlattenConfig(stored), b = FlattenConfig(requested);
  for (const auto& [key, value] : a) {
    if (key == "task" || !InIdentity(stored, key)) continue;  // what computes nothing here
    const auto it = b.find(key);
    if (it != b.end() && it->second != value) {
      throw InputError(Msg("checkpoint '", path, "' was made with ", key, " = ", value,
                           " but the config has ", key, " = ", it->second));
    }
  }
}

}  // namespace mtp::policy
