// PLACEHOLDER until its owner lands it: registers the subcommand so the tool links.
#include "bench/cli/commands.h"
#include "common/error.h"

namespace mtp::cli {
void AddFlowAccuracyCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("flow-accuracy", "(not built yet)");
  cmd->callback([] { throw InputError("subcommand 'flow-accuracy' is not built yet"); });
}
}  // namespace mtp::cli
