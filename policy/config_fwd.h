// Forward declarations for the config headers of the policy families (policy/<family>/
// <family>_config.h), which policy/config.h includes: they name these types before they exist.
#pragma once

namespace mtp {
class ConfigFields;
}
namespace mtp::policy {
struct PolicyConfig;
struct PolicyFamily;
}  // namespace mtp::policy
