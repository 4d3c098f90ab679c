// `mtpbench replay FILE.h5`: re-simulates every episode of a dataset from its first env_state
// with its recorded actions; reports the largest state deviation and whether each episode's
// success is reproduced. Exits 1 if any success is not reproduced.
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "bench/cli/commands.h"
#include "common/error.h"
#include "tasks/demos.h"
#include "tasks/registry.h"

namespace mtp::cli {

void AddReplayCommand(CLI::App& app) {
  auto file = std::make_shared<std::string>();
  auto verbose = std::make_shared<bool>(false);
  auto task = std::make_shared<std::string>();
  auto mode = std::make_shared<std::string>();
  auto* cmd = app.add_subcommand("replay", "re-simulate a demonstration dataset and compare");
  cmd->add_option("file", *file, "trajectory .h5 file")->required();
  cmd->add_flag("--per-episode", *verbose, "print one JSON line per episode");
  cmd->add_option("--task", *task, "refuse a dataset of another task");
  cmd->add_option("--control-mode", *mode, "refuse a dataset of another control mode");
  cmd->callback([file, verbose, task, mode] {
    if (!task->empty()) tasks::MakeTask(*task);  // unknown name: error listing known tasks
    const auto eps = tasks::ReplayDataset(*file, *task, *mode);
    double max_dev = 0;
    int reproduced = 0;
    std::vector<int> not_reproduced;
    for (const auto& e : eps) {
      max_dev = std::max(max_dev, e.max_state_deviation);
      const bool same = e.replayed_success == e.stored_success;
      if (same)
        ++reproduced;
      else
        not_reproduced.push_back(e.episode_id);
      if (*verbose)
        std::printf("%s\n", nlohmann::json({{"episode_id", e.episode_id},
                                            {"max_state_deviation", e.max_state_deviation},
                                            {"stored_success", e.stored_success},
                                            {"replayed_success", e.replayed_success}})
                                .dump()
                                .c_str());
    }
    std::printf("%s\n", nlohmann::json({{"file", *file},
                                        {"episodes", eps.size()},
                                        {"max_state_deviation", max_dev},
                                        {"success_reproduced", reproduced},
                                        {"not_reproduced", not_reproduced}})
                            .dump()
                            .c_str());
    if (!not_reproduced.empty())
      throw std::runtime_error(Msg("replay: success not reproduced in ", not_reproduced.size(),
                                   " of ", eps.size(), " episodes of '", *file, "'"));
  });
}

}  // namespace mtp::cli
