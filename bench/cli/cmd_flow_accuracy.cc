// `mtpbench flow-accuracy`: end-point error and time of every flow method on synthetic and
// rendered rollout pairs (bench/eval/flow_accuracy.h), written to results/flow_accuracy.md and
// its per-method summary to results/flow_accuracy.csv.
#include <spdlog/spdlog.h>

#include <cstdio>
#include <memory>
#include <sstream>

#include "bench/cli/commands.h"
#include "bench/eval/flow_accuracy.h"
#include "bench/eval/record.h"
#include "common/error.h"
#include "flow/estimator.h"
#include "tasks/env.h"

namespace mtp::cli {
namespace {

struct Args {
  std::string out = "results/flow_accuracy.md";
  eval::FlowAccuracyOptions options;
};

void Run(const Args& args, const std::string& command) {
  const eval::FlowAccuracyResult result = eval::RunFlowAccuracy(args.options);
  const std::string md = eval::FlowAccuracyMarkdown(result, args.options, command);
  const std::string csv = eval::FlowAccuracySummaryPath(args.out);
  eval::WriteTextAtomic(args.out, md);
  eval::WriteTextAtomic(csv, eval::FlowAccuracySummaryCsv(eval::SummarizeFlowAccuracy(result)));
  std::printf("%s", md.c_str());
  spdlog::info("flow-accuracy: wrote {} and {}", args.out, csv);
}

}  // namespace

void AddFlowAccuracyCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "flow-accuracy", "EPE and time of every flow method on synthetic and rollout pairs");
  auto args = std::make_shared<Args>();
  args->options.methods = flow::FlowMethods();
  cmd->add_option("--out", args->out,
                  "markdown report to write (its summary CSV goes beside it, extension .csv)");
  cmd->add_option("--methods", args->options.methods, "methods to evaluate")
      ->check(CLI::IsMember(flow::FlowMethods()));
  cmd->add_option("--size", args->options.size,
                  "side of every pair, px (rollout frames resized to it as a policy with this "
                  "obs.image_size sees them)")
      ->check(CLI::Range(16, 1024));
  cmd->add_option("--seeds", args->options.seeds, "synthetic textures per motion")
      ->check(CLI::Range(1, 100));
  cmd->add_option("--episodes", args->options.episodes, "expert rollouts per task")
      ->check(CLI::Range(1, 100));
  cmd->add_option("--pairs-per-episode", args->options.pairs_per_episode,
                  "frame pairs kept per rollout")
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--stride", args->options.stride, "keep every stride-th step of a rollout")
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--seed", args->options.seed, "seed of the synthetic textures and the rollouts")
      ->check(kSeedValue);
  cmd->add_option("--condition", args->options.condition,
                  "visual perturbation of the rollout frames (the truth stays the scene's motion)")
      ->check(CLI::IsMember(tasks::ConditionNames()));
  cmd->add_flag("!--no-rollouts", args->options.rollouts,
                "synthetic pairs only (no renderer needed)");
  cmd->add_option("--write-test-data", args->options.write_test_data,
                  "also write the first rollout pair(s) of each task to this folder (the fixed "
                  "pairs of tests/data/flow)");
  cmd->add_option("--test-pairs-per-task", args->options.test_pairs_per_task,
                  "pairs per task written");
  cmd->add_option("--repeat", args->options.repeat, "timed runs per pair (the fastest counts)")
      ->check(CLI::Range(1, 100));
  cmd->callback([args] {
    const Args& a = *args;
    const eval::FlowAccuracyOptions& o = a.options;
    std::ostringstream c;
    c << "mtpbench flow-accuracy --out " << a.out << " --size " << o.size << " --seeds " << o.seeds
      << " --episodes " << o.episodes << " --pairs-per-episode " << o.pairs_per_episode
      << " --stride " << o.stride << " --seed " << o.seed << " --repeat " << o.repeat
      << (o.condition == "clean" ? "" : " --condition " + o.condition)
      << (o.rollouts ? "" : " --no-rollouts");
    if (o.methods != flow::FlowMethods()) {
      c << " --methods";
      for (const auto& m : o.methods) c << " " << m;
    }
    Run(a, c.str());
  });
}

}  // namespace mtp::cli
