#!/usr/bin/env bash
# The main job on its built-in default: builds mtpbench, then runs the quick end-to-end pipeline
# on PushCube: scripted-expert demonstrations -> replay check -> flow accuracy -> FP training on
# the quick preset -> microbenchmarks (JSON, plus a Markdown table of their medians). Everything
# lands in runs/main/ (override: $1). About 8 minutes on 2 cores after the build.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/main}
task=${MTP_TASK:-PushCube}
bash scripts/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release -j"$(nproc)"
bin=build/release/bench
mkdir -p "$out"
set -x
"$bin/mtpbench" demos --task "$task" --episodes 20 --out "$out/demos/$task" --force
"$bin/mtpbench" replay "$out/demos/$task"/trajectory.rgb.*.h5
"$bin/mtpbench" flow-accuracy --out "$out/flow_accuracy.md"
"$bin/mtpbench" train --policy fp --task "$task" --preset quick --data "$out/demos/$task" \
  --out "$out/fp_quick_$task.ckpt"
# The paper preset's policy benchmarks take ~20 min on 2 cores (batch-128 ResNet18 train
# steps, encoders without oneDNN): the main job runs quick and cpu unless MTP_BENCH_PRESETS is
# set (empty: all three).
for b in bench_physics bench_render bench_flow bench_policy bench_tasks; do
  MTP_ROOT=$PWD MTP_BENCH_PRESETS=${MTP_BENCH_PRESETS-quick,cpu} "$bin/$b" --benchmark_out_format=json \
    --benchmark_out="$out/$b.json" --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
done
python3 scripts/bench-summary.py "$out"/bench_*.json > "$out/bench_summary.md"
set +x
echo "main job done: results in $out/"
