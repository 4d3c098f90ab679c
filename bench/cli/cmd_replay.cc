// PLACEHOLDER until its owner lands it: registers the subcommand so the tool links.
#include "bench/cli/commands.h"
#include "common/error.h"

namespace mtp::cli {
void AddReplayCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("replay", "(not built yet)");
  cmd->callback([] { throw InputError("subcommand 'replay' is not built yet"); });
}
}  // namespace mtp::cli
