#include "common/config.h"

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "common/config_fields.h"

namespace mtp {

YAML::Node LoadYamlFile(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw InputError(Msg("config '", path, "' is a folder, not a YAML file"));
  std::ifstream in(path);
  if (!in) throw InputError(Msg("cannot read config '", path, "': ", std::strerror(errno)));
  try {
    return YAML::Load(in);
  } catch (const YAML::Exception& e) {
    throw InputError(Msg("config '", path, "' is not valid YAML: ", e.what()));
  }
}

void RejectUnknownKeys(const YAML::Node& node, const std::string& where,
                       const std::set<std::string>& known) {
  if (!node || !node.IsMap()) return;
  std::set<std::string> seen;
  for (const auto& kv : node) {
    const auto key = kv.first.as<std::string>();
    // YAML leaves a repeated key to the reader; ours would silently keep one of the values.
    if (!seen.insert(key).second)
      throw InputError(
          Msg("config key '", where.empty() ? key : where + "." + key, "' is given twice"));
    if (!known.count(key)) {
      throw InputError(UnknownName("config key", where.empty() ? key : where + "." + key,
                                   std::vector<std::string>(known.begin(), known.end())));
    }
  }
}

std::string ProjectRoot() {
  if (const char* env = std::getenv("MTP_ROOT"); env && *env) return env;
  return MTP_SOURCE_DIR;
}

std::string AssetPath(const std::string& relative) { return ProjectRoot() + "/assets/" + relative; }

}  // namespace mtp
