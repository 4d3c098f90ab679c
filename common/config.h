// Helpers for plain config structs read from YAML: every key read
// through these names itself in the error when its value is missing, of the wrong type or out of
// range, and unknown keys are rejected so that a typo never silently falls back to a default.
#pragma once

#include <yaml-cpp/yaml.h>

#include <set>
#include <string>
#include <vector>

#include "common/error.h"

namespace mtp {

// Loads a YAML file; throws InputError if it is missing, unreadable or malformed.
YAML::Node LoadYamlFile(const std::string& path);

// Reads `node[key]` into `*value` if present (the default stays otherwise). `where` prefixes the
// key in error messages, e.g. "train.lr".
template <typename T>
void ReadKey(const YAML::Node& node, const std::string& where, const std::string& key, T* value) {
  if (!node || !node[key]) return;
  try {
    *value = node[key].as<T>();
  } catch (const YAML::Exception&) {
    throw InputError(Msg("config key '", where.empty() ? key : where + "." + key,
                         "' has a bad value '", YAML::Dump(node[key]), "'"));
  }
}

// Throws InputError naming the first key of `node` not in `known`.
void RejectUnknownKeys(const YAML::Node& node, const std::string& where,
                       const std::set<std::string>& known);

// Throws InputError "config key 'where' must be <what>, got <value>" unless ok.
template <typename T>
void Require(bool ok, const std::string& where, const char* what, const T& value) {
  if (!ok) throw InputError(Msg("config key '", where, "' must be ", what, ", got ", value));
}

// The folder holding assets/ and configs/: $MTP_ROOT if set, else the source tree at build time.
std::string ProjectRoot();
// ProjectRoot() + "/assets/" + relative.
std::string AssetPath(const std::string& relative);

}  // namespace mtp
