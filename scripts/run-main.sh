#!/usr/bin/env bash
# The main job: builds mtpbench, then `mtpbench run`: the quick suite (configs/suites/quick.yaml:
# PushCube, DP and MTP on the quick preset, clean and green light, 3 sampling seeds x 50
# episodes) from nothing into results/quick/ (records, tables, plots; demonstrations and
# checkpoints in results/store/), then the flow-accuracy suite (results/flow_accuracy.md and its
# summary CSV) and the microbenchmarks with JSON output and a Markdown table
# of their medians in runs/main/ (override: $1). About 15 minutes for the suite on 2 cores after
# the build, plus ~5 minutes of microbenchmarks.
set -euo pipefail
cd "$(dirname "$0")/.."
# shellcheck source=pin-kernels.sh
source scripts/pin-kernels.sh
out=${1:-runs/main}
bash scripts/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release -j"$(nproc)"
bin=build/release/bench
mkdir -p "$out"
set -x
# The quick suite on every core: one MPI rank per core when OpenMPI is installed (install-deps
# installs it), so its two trainings and 12 cells run side by side; else one process.
if command -v mpirun >/dev/null; then
  as_root=()
  if [[ $(id -u) -eq 0 ]]; then as_root=(--allow-run-as-root); fi
  mpirun "${as_root[@]}" --oversubscribe -np "$(nproc)" "$bin/mtpbench" run
else
  "$bin/mtpbench" run
fi
"$bin/mtpbench" flow-accuracy --out results/flow_accuracy.md
# The paper preset's policy benchmarks take ~20 min on 2 cores (batch-128 ResNet18 train
# steps, encoders without oneDNN): the main job runs quick and cpu unless MTP_BENCH_PRESETS is
# set (empty: all three).
for b in bench_physics bench_render bench_flow bench_policy bench_tasks; do
  MTP_ROOT=$PWD MTP_BENCH_PRESETS=${MTP_BENCH_PRESETS-quick,cpu} "$bin/$b" --benchmark_out_format=json \
    --benchmark_out="$out/$b.json" --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
done
python3 scripts/bench-summary.py "$out"/bench_*.json > "$out/bench_summary.md"
set +x
echo "main job done: results/quick/tables.md, results/quick/plots/, benchmarks in $out/"
