#include "bench/eval/store_names.h"

#include <cctype>
#include <vector>

#include "common/error.h"
#include "policy/config.h"
#include "policy/registry.h"

namespace mtp::eval {
namespace {

bool StartsWith(const std::string& s, const std::string& prefix) {
  return s.compare(0, prefix.size(), prefix) == 0;
}

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// The longest of `names` that `s` starts with, followed by '_' ("" if none).
std::string LongestPrefix(const std::string& s, const std::vector<std::string>& names) {
  std::string best;
  for (const auto& n : names)
    if (n.size() > best.size() && StartsWith(s, n + "_")) best = n;
  return best;
}

// Reads the decimal number at s[*pos..] and advances *pos; false if there is none.
bool ReadNumber(const std::string& s, size_t* pos, int* out) {
  const size_t start = *pos;
  long value = 0;
  while (*pos < s.size() && std::isdigit(static_cast<unsigned char>(s[*pos])) && *pos - start < 9)
    value = value * 10 + (s[(*pos)++] - '0');
  *out = static_cast<int>(value);
  return *pos > start;
}

}  // namespace

std::string CheckpointName::File() const {
  return Msg(policy, "_", preset, "_", hash, "_d", demos, "_s", seed, ".ckpt");
}

std::optional<CheckpointName> CheckpointName::Parse(const std::string& file_name) {
  std::string s = file_name;
  for (const char* extra : {".log.csv", ".config.yaml"})
    if (EndsWith(s, std::string(".ckpt") + extra)) s.resize(s.size() - std::string(extra).size());
  if (!EndsWith(s, ".ckpt")) return std::nullopt;
  s.resize(s.size() - 5);
  CheckpointName n;
  n.policy = LongestPrefix(s, policy::PolicyNames());
  if (n.policy.empty()) return std::nullopt;
  s = s.substr(n.policy.size() + 1);
  n.preset = LongestPrefix(s, policy::PresetNames());
  if (n.preset.empty()) return std::nullopt;
  s = s.substr(n.preset.size() + 1);
  // <hash>_d<demos>_s<seed>: the hash is hex digits only, so the first '_' ends it.
  const size_t cut = s.find('_');
  if (cut == std::string::npos || cut == 0) return std::nullopt;
  n.hash = s.substr(0, cut);
  for (char c : n.hash)
    if (!std::isxdigit(static_cast<unsigned char>(c))) return std::nullopt;
  size_t pos = cut;
  if (s.compare(pos, 2, "_d") != 0) return std::nullopt;
  pos += 2;
  if (!ReadNumber(s, &pos, &n.demos) || s.compare(pos, 2, "_s") != 0) return std::nullopt;
  pos += 2;
  if (!ReadNumber(s, &pos, &n.seed) || pos != s.size()) return std::nullopt;
  return n;
}

}  // namespace mtp::eval
