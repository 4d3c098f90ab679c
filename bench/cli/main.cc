// mtpbench: the command-line tool. Bad input is reported as one line on stderr with exit code 2;
// failures of the outside world (files, EGL) exit with code 3; a broken invariant aborts.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>

#include "bench/cli/commands.h"
#include "common/build_info.h"
#include "common/error.h"
#include "common/exit_code.h"
#include "common/machine.h"

int main(int argc, char** argv) {
  // Before any allocation of note (common/machine.h: MTP's training steps 2-4x faster).
  const bool heap_tuned = mtp::KeepLargeAllocationsInHeap();
  CLI::App app{"mtpbench: simulation benchmark harness for visuomotor robot policies"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("mtpbench ") + mtp::BuildVersion() + " (commit " +
                                        mtp::BuildCommit() + ")");
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}));
  app.parse_complete_callback([&] { spdlog::set_level(spdlog::level::from_str(log_level)); });

  mtp::cli::AddEnvCommand(app);
  mtp::cli::AddRenderCommand(app);
  mtp::cli::AddVideoCommand(app);
  mtp::cli::AddDemosCommand(app);
  mtp::cli::AddReplayCommand(app);
  mtp::cli::AddFlowCommand(app);
  mtp::cli::AddTrainCommand(app);
  mtp::cli::AddFlowAccuracyCommand(app);
  mtp::cli::AddProfileCommand(app);
  mtp::cli::AddEvalCommand(app);
  mtp::cli::AddSuiteCommand(app);
  mtp::cli::AddTablesCommand(app);
  mtp::cli::AddPlotCommand(app);
  mtp::cli::AddRunCommand(app);

  spdlog::set_pattern("[%H:%M:%S] [%^%l%$] %v");
  spdlog::set_default_logger(spdlog::stderr_color_mt("mtpbench"));
  // (Refused under the address sanitizer's allocator, for one.)
  if (!heap_tuned) spdlog::debug("malloc settings refused; training steps may be slower");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version print through CLI11 and exit 0; every other parse error is bad input.
    if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) return app.exit(e);
    mtp::PrintError(std::string(e.what()) + " (see --help)");
    return 2;
  } catch (const std::exception& e) {
    mtp::PrintError(e.what());
    return mtp::ExitCodeOf(e);
  }
  return 0;
}
