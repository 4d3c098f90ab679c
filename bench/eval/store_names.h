// The names of what a suite keeps in its store, written and parsed in one place.
//   checkpoints/<task>/<policy>_<preset>_<hash>_d<demos>_s<seed>.ckpt   (+ .log.csv, .config.yaml)
// <hash> is the first 10 hex digits of the config's identity (policy::IdentityText). Policy and
// preset names hold '_' themselves (mtp_dis, fp_single_obs), so a name is parsed against the
// registered policy and preset names, never by splitting at '_'.
#pragma once

#include <optional>
#include <string>

namespace mtp::eval {

struct CheckpointName {
  std::string policy;  // registered policy name
  std::string preset;
  std::string hash;  // 10 hex digits of the identity's hash
  int demos = 0;
  int seed = 0;

  // "<policy>_<preset>_<hash>_d<demos>_s<seed>.ckpt"
  std::string File() const;

  // A checkpoint's file name, or that of its training log (".ckpt.log.csv") or config sidecar
  // (".ckpt.config.yaml"); nullopt for any other name, or one whose policy or preset is not
  // registered.
  static std::optional<CheckpointName> Parse(const std::string& file_name);
};

}  // namespace mtp::eval
