// PLACEHOLDER until its owner lands it: registers the subcommand so the tool links.
#include "bench/cli/commands.h"
#include "common/error.h"

namespace mtp::cli {
void AddEnvCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("env", "(not built yet)");
  cmd->callback([] { throw InputError("subcommand 'env' is not built yet"); });
}
}  // namespace mtp::cli
