#include "bench/eval/record.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/build_info.h"
#include "common/config_fields.h"
#include "common/error.h"
#include "common/files.h"
#include "common/machine.h"
#include "policy/torchscript/torchscript_policy.h"

namespace mtp::eval {
namespace fs = std::filesystem;

namespace {
constexpr std::uint64_t kFnvOffset = 0xcbf29ce484222325ULL, kFnvPrime = 0x100000001b3ULL;

std::string Hex(std::uint64_t h) {
  char buf[17];
  std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(h));
  return buf;
}
}  // namespace

std::string HashText(const std::string& text) {
  std::uint64_t h = kFnvOffset;
  for (unsigned char c : text) h = (h ^ c) * kFnvPrime;
  return Hex(h);
}

std::string HashFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(Msg("cannot read '", path, "' to hash it"));
  std::uint64_t h = kFnvOffset;
  char buf[1 << 16];
  while (in) {
    in.read(buf, sizeof(buf));
    const std::streamsize n = in.gcount();
    for (std::streamsize i = 0; i < n; ++i)
      h = (h ^ static_cast<unsigned char>(buf[i])) * kFnvPrime;
  }
  return "fnv1a64:" + Hex(h);
}

std::string HashPolicyFile(const std::string& path) {
  if (!policy::IsTorchScriptSpec(path)) return HashFile(path);
  const std::string model = policy::TorchScriptModelPath(path, policy::ReadTorchScriptSpec(path));
  return HashFile(path) + "+" + HashFile(model);
}

std::string UtcNow() {
  std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

namespace {
nlohmann::json SettingsJson(const EvalSettings& s, int episode_steps, int batch) {
  return {{"episodes", s.episodes},
          {"episode_steps", episode_steps},
          {"batch", batch},
          {"first_env_seed", s.first_env_seed}};
}
}  // namespace

std::string RecordFingerprint(const policy::PolicyConfig& config,
                              const std::string& checkpoint_hash, const EvalSettings& settings,
                              int episode_steps, int batch) {
  return HashText(policy::IdentityText(config) + "\n" + checkpoint_hash + "\n" +
                  SettingsJson(settings, episode_steps, batch).dump());
}

std::string RecordFingerprint(const nlohmann::json& record, const std::string& where) {
  try {
    const auto config = policy::ReadStoredConfig(record.at("policy_config").get<std::string>(),
                                                 Msg(where, ": policy_config"));
    const auto& s = record.at("settings");
    EvalSettings settings;
    settings.episodes = s.at("episodes").get<int>();
    settings.first_env_seed = s.at("first_env_seed").get<std::uint64_t>();
    return RecordFingerprint(config, record.at("checkpoint").at("hash").get<std::string>(),
                             settings, s.at("episode_steps").get<int>(), s.at("batch").get<int>());
  } catch (const nlohmann::json::exception& e) {
    throw InputError(Msg(where, ": not a complete record (", e.what(), ")"));
  }
}

nlohmann::json CellIdentityJson(const CellIdentity& id) {
  return {{"suite", id.suite},
          {"task", id.task},
          {"method", id.method},
          {"policy", id.policy},
          {"preset", id.preset},
          {"condition", id.condition},
          {"sampling_seed", id.sampling_seed},
          {"label", id.label.empty() ? id.method : id.label},
          {"paper", id.paper},
          {"table", id.table},
          {"figure_x", id.figure_x},
          {"method_index", id.method_index}};
}

CellIdentity CellIdentityFromJson(const nlohmann::json& j) {
  CellIdentity id;
  id.suite = j.value("suite", "");
  id.task = j.at("task").get<std::string>();
  id.method = j.at("method").get<std::string>();
  id.policy = j.value("policy", "");
  id.preset = j.value("preset", "");
  id.condition = j.at("condition").get<std::string>();
  id.sampling_seed = j.at("sampling_seed").get<std::uint64_t>();
  id.label = j.value("label", id.method);
  id.paper = j.value("paper", "");
  id.table = j.value("table", "");
  id.figure_x = j.value("figure_x", 0.0);
  id.method_index = j.value("method_index", 0);
  return id;
}

namespace {

// The vector width ATen's CPU kernels were told to use (ATEN_CPU_CAPABILITY, which
// scripts/pin-kernels.sh sets), or "auto" (ATen's own choice for this CPU; libtorch does not
// export which one it made).
std::string CpuCapability() {
  const char* env = std::getenv("ATEN_CPU_CAPABILITY");
  return env && *env ? env : "auto";
}

}  // namespace

nlohmann::json MakeRecord(const CellIdentity& id, const std::string& policy_config_yaml,
                          const CheckpointRef& checkpoint, const EvalSettings& settings,
                          const CellResult& result) {
  nlohmann::json episodes = nlohmann::json::array();
  double ret = 0.0;
  int at_end = 0;
  for (const auto& e : result.episodes) {
    episodes.push_back({{"index", e.index},
                        {"env_seed", e.env_seed},
                        {"success_once", e.success_once},
                        {"success_at_end", e.success_at_end},
                        {"first_success_step", e.first_success_step},
                        {"normalized_return", e.normalized_return},
                        {"steps", e.steps},
                        {"wall_seconds", e.wall_seconds}});
    ret += e.normalized_return;
    at_end += e.success_at_end;
  }
  const int n = static_cast<int>(result.episodes.size());
  const MachineInfo m = CurrentMachine();
  nlohmann::json j;
  j["format"] = kRecordFormatVersion;
  j["cell"] = CellIdentityJson(id);
  j["fingerprint"] =
      RecordFingerprint(policy::ReadStoredConfig(policy_config_yaml, "policy config"),
                        checkpoint.hash, settings, result.episode_steps, result.batch);
  j["policy_config"] = policy_config_yaml;
  j["checkpoint"] = {
      {"path", checkpoint.path}, {"hash", checkpoint.hash}, {"step", checkpoint.step}};
  j["settings"] = SettingsJson(settings, result.episode_steps, result.batch);
  j["summary"] = {{"episodes", n},
                  {"successes", result.successes()},
                  {"success_rate", n > 0 ? static_cast<double>(result.successes()) / n : 0.0},
                  {"success_at_end_rate", n > 0 ? static_cast<double>(at_end) / n : 0.0},
                  {"mean_normalized_return", n > 0 ? ret / n : 0.0}};
  j["episodes"] = episodes;
  j["provenance"] = {{"commit", BuildCommit()},
                     {"host", m.host},
                     {"cpu", m.cpu},
                     {"cores", m.cores},
                     {"blas", m.blas},
                     {"blas_core", m.blas_core},
                     {"cpu_capability", CpuCapability()},
                     {"date", UtcNow()},
                     {"wall_seconds", result.wall_seconds},
                     {"policy_seconds", result.policy_seconds},
                     {"chunks", result.chunks},
                     {"threads", settings.threads},
                     {"device", settings.device}};
  return j;
}

void WriteTextAtomic(const std::string& path, const std::string& text) {
  const fs::path p(path);
  std::error_code ec;
  if (p.has_parent_path()) fs::create_directories(p.parent_path(), ec);
  RemoveStaleTemps(path);
  const std::string tmp = TempPathFor(path);
  bool written = false;
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (out) {
      out << text;
      out.flush();
      written = static_cast<bool>(out);
    }
  }
  if (written) fs::rename(tmp, path, ec);
  if (!written || ec) {
    std::error_code rm;
    fs::remove(tmp, rm);  // a failed write leaves nothing behind
    throw SystemError(written ? Msg("cannot rename '", tmp, "' to '", path, "': ", ec.message())
                              : Msg("cannot write '", path, "'"));
  }
}

void WriteJsonAtomic(const std::string& path, const nlohmann::json& j) {
  WriteTextAtomic(path, j.dump(1) + "\n");
}

nlohmann::json ReadRecord(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(Msg("cannot read record '", path, "'"));
  std::stringstream ss;
  ss << in.rdbuf();
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(ss.str());
  } catch (const std::exception& e) {
    throw InputError(Msg("record '", path, "' is not valid JSON"));
  }
  if (!j.is_object() || !j.contains("format") || !j.contains("cell") || !j.contains("episodes") ||
      !j.contains("fingerprint")) {
    throw InputError(Msg("record '", path, "' is not an evaluation record (format, cell, ",
                         "fingerprint, episodes)"));
  }
  if (j["format"] != kRecordFormatVersion)
    throw InputError(Msg("record '", path, "' has format ", j["format"].dump(), ", expected ",
                         kRecordFormatVersion));
  return j;
}

std::string RecordFileName(const CellIdentity& id) {
  return Msg(id.task, "__", id.method, "__", id.condition, "__seed", id.sampling_seed, ".json");
}

}  // namespace mtp::eval
