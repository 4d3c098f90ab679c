#!/usr/bin/env bash
# Fuzz test of the CLI's bad-input handling ($1 = the mtpbench binary): bad flags and suite
# files over the subcommands (negative, NaN, huge, empty and duplicate values; paths that are
# folders, missing, or under a regular file). Each case must exit 2 (bad input) or, where an
# output cannot be written, 2 or 3 (README, "The command-line tool"), print exactly one stderr
# line naming the input, and leave the files of a "precious" folder (a results folder and a
# store, made first) untouched. Every failing case is printed as one line
# "FAIL: ARGS -> exit N: STDERR [what was wanted]"; the test exits 1 at the end if any failed.
#
# Every case fails (or, while a defect lasts, is accepted) during argument or input validation,
# with at most one 1-step episode: one process (~1 s here) per case; each runs under timeout 20.
# To add a case, add a row to a table below. KEEP_TMP=1 keeps the temporary folder.
# The tables' command and default arrays are used by name (run_table), which shellcheck misses.
# shellcheck disable=SC2034
set -u
bin="$1"
[[ $bin == /* ]] || bin="$PWD/$bin"
here="$(cd "$(dirname "$0")" && pwd)"
export MTP_ROOT="${MTP_ROOT:-$(cd "$here/../.." && pwd)}"
# shellcheck source-path=SCRIPTDIR source=cli_lib.sh
source "$here/cli_lib.sh"
CLI_KEEP_GOING=1
CLI_TIMEOUT=20
tmp=$(mktemp -d)
[ -n "${KEEP_TMP:-}" ] && echo "tmp: $tmp"
trap '[ -n "${KEEP_TMP:-}" ] || rm -rf "$tmp"' EXIT
# Every path below is relative to $tmp, so that the FAIL lines stay short.
cd "$tmp" || exit 1

# table_row LINE: the shell words of LINE in the array row; false for a comment or blank line,
# and for a line that does not parse (a FAIL).
table_row() {
  row=()
  [[ $1 =~ ^[[:space:]]*(#|$) ]] && return 1
  eval "row=($1)" 2>/dev/null && [ "${#row[@]}" -ge 2 ] && return 0
  fail "bad table row: $1"
  return 1
}

# run_table PREFIX DEFAULTS < TABLE: one expect_error per row "RCS SUBSTRING ARG..." (shell
# words, so an RCS like '2|3' is quoted; $variables expand; '#' lines are comments), running
# PREFIX... ARG... DEFAULTS...
# PREFIX and DEFAULTS name arrays; DEFAULTS holds flag/value pairs, a pair is left out where
# the row gives the flag itself (CLI11 refuses a flag given twice, which would pass the case).
run_table() {
  local -n prefix_="$1" defaults_="$2"
  local line i
  local -a extra
  while IFS= read -r line; do
    table_row "$line" || continue
    extra=()
    for ((i = 0; i < ${#defaults_[@]}; i += 2)); do
      [[ " ${row[*]:2} " == *" ${defaults_[i]} "* ]] ||
        extra+=("${defaults_[i]}" "${defaults_[i + 1]}")
    done
    expect_error "${row[0]}" "${row[1]}" "${prefix_[@]}" "${row[@]:2}" "${extra[@]}"
  done
}
none=()

# ---- the precious folder: a store (1 demonstration, a 1-step checkpoint) and a results folder
# (1 record of the repository's quick suite), plus a hidden file and a regular file where the
# cases need a folder ----
mkdir -p work precious/results/tiny/records
demos=precious/store/demos/PushCube
ckpt=precious/store/checkpoints/PushCube/fp.ckpt
setup() {  # ARGS...: one setup run; its output is shown if it fails
  "$bin" "$@" >work/setup.log 2>&1 </dev/null && return 0
  cat work/setup.log
  echo "FAIL: setup: mtpbench $*"
  exit 1
}
setup demos --task PushCube --episodes 1 --out "$demos"
mkdir -p "$(dirname "$ckpt")"
setup train --policy fp --preset quick --task PushCube --data "$demos" --out "$ckpt" \
  --iterations 1 --no-progress
records=("$MTP_ROOT"/results/quick/records/*.json)
cp "${records[0]}" precious/results/tiny/records/ ||
  { echo "FAIL: setup: no record in $MTP_ROOT/results/quick/records"; exit 1; }
echo "dot file" >precious/.hidden
echo "a file, not a folder" >precious/file
before=$(snapshot precious)

# Inputs of the cases: a valid 16 x 16 image, a corrupt checkpoint, suite files.
{
  printf 'P3\n16 16\n255\n'
  for i in $(seq 256); do echo "$((i % 7 * 30)) $((i % 5 * 50)) $((i % 3 * 90))"; done
} >work/img.ppm
echo "not a checkpoint" >work/corrupt.ckpt

# suite_yaml [KEY VALUE]: a small valid suite (2 episodes of 1 step, 1 demo, 1 iteration) with
# KEY set to VALUE (its line replaced, or added); KEY "method.K" adds K to the method's map.
suite_yaml() {
  local key="${1:-}" value="${2:-}" k
  local -A v=([name]=fuzz [tasks]="[PushCube]" [conditions]="[clean]" [seeds]="[22]"
    [episodes]=2 [episode_steps]=1 [demos]=1 [iterations]=1)
  local keys=(name tasks conditions seeds episodes episode_steps demos iterations)
  local method="policy: fp, preset: quick, label: FP"
  if [[ $key == method.* ]]; then
    method+=", ${key#method.}: $value"
  elif [ -n "$key" ]; then
    [ -n "${v[$key]+set}" ] || keys+=("$key")
    v[$key]=$value
  fi
  printf 'methods:\n  - {%s}\n' "$method"
  for k in "${keys[@]}"; do printf '%s: %s\n' "$k" "${v[$k]}"; done
}
suite_yaml >work/base.yaml
plan=(--plan --out work/results/fuzz --store work/store)

# ---- suite files: out-of-range, NaN, huge and duplicate values, a folder as the world file,
# checked with --plan (validation only; the base suite is accepted, and a case's error must
# name its key). Each row: RCS SUBSTRING KEY VALUE; the file is named after KEY=VALUE so that
# a FAIL line says what it holds ----
n=0
while IFS= read -r line; do
  table_row "$line" || continue
  n=$((n + 1))
  file="work/suite_${n}_$(tr -cs 'A-Za-z0-9._=-' '_' <<<"${row[2]}=${row[3]}" | sed 's/_*$//').yaml"
  suite_yaml "${row[2]}" "${row[3]}" >"$file"
  expect_error "${row[0]}" "${row[1]}" suite "$file" "${plan[@]}"
done <<'EOF'
# exit  the error names   key               value
2       seeds             seeds             '[22, 22]'
# episode 1 of 2 would run on env seed 2^64 (wraps to 0, a demonstration seed)
2       first_env_seed    first_env_seed    18446744073709551615
2       tasks             tasks             '[PushCube, PushCube]'
2       conditions        conditions        '[clean, clean]'
2       world             world             precious/results
2       figure_x          method.figure_x   .nan
2       iterations        method.overrides  '{train: {iterations: -1}}'
EOF

# ---- suite / run: the command line, and a suite file that is a folder ----
suite_cmd=(suite work/base.yaml --plan)
suite_defaults=(--out work/results/fuzz --store work/store)
run_table suite_cmd suite_defaults <<'EOF'
# exit  the error names      the bad input
2       threads              --threads 1000
2       threads              --threads -1
EOF
run_table none none <<'EOF'
2       precious/results     suite precious/results --plan
2       precious/results     run --suite precious/results --plan --out work/results/quick --store work/store
EOF

# ---- eval: sampling seeds, env seeds, threads, outputs. The defaults (a real checkpoint, one
# 1-step episode) make a case that is accepted finish in ~2 s; --threads 1000 uses a corrupt
# checkpoint instead (settings are checked before the checkpoint is read; a real one would roll
# out with 1000 threads, ~50 s). "first": the error may name --first-env-seed or
# eval.first_env_seed ----
eval_cmd=(eval --task PushCube --no-progress)
eval_defaults=(--checkpoint "$ckpt" --seeds 22 --episodes 1 --episode-steps 1 --out work/eval.json)
run_table eval_cmd eval_defaults <<'EOF'
# exit  the error names      the bad input
2       seeds                --seeds 22,22
2       seeds                --seeds ''
2       first                --first-env-seed -1
# episode 1 of 2 would run on env seed 2^64 (wraps to 0, a demonstration seed)
2       first                --first-env-seed 18446744073709551615 --episodes 2
2       threads              --threads 1000 --checkpoint work/corrupt.ckpt
# outputs under a regular file: bad input, refused before the rollout (after it, the failed
# write would exit 3)
2       precious/file        --out precious/file/eval.json
'2|3'   --video              --video precious/file --video-episodes 0
EOF

# ---- train: a folder as --config ----
train_cmd=(train --policy fp --task PushCube --no-progress)
train_defaults=(--data "$demos" --iterations 1 --out work/train.ckpt)
run_table train_cmd train_defaults <<'EOF'
# exit  the error names      the bad input
2       precious/results     --config precious/results
2       max-episodes         --max-episodes -3
2       max-episodes         --max-episodes 0
EOF

# ---- env: a folder as --actions (no --steps: it would fail on the action count instead), a
# negative seed (an unsigned option) ----
env_cmd=(env)
run_table env_cmd none <<'EOF'
# exit  the error names      the bad input
2       precious/results     --actions precious/results
2       seed                 --seed -1 --steps 1
EOF

# ---- tables: the paper's numbers CSV missing or a folder (where it is accepted, the tables are
# written into the precious results folder) ----
tables_cmd=(tables)
tables_defaults=(--results precious/results/tiny)
run_table tables_cmd tables_defaults <<'EOF'
# exit  the error names      the bad input
2       work/missing.csv     --paper work/missing.csv
2       precious/results     --paper precious/results
EOF

# ---- profile, render, video: negative counts and seeds, a folder as the output ----
# (render logs its EGL device at info level on stderr: --log-level warn keeps it to the error)
profile_cmd=(profile --policy fp --task PushCube)
profile_defaults=(--steps 1 --warmup 0)
run_table profile_cmd profile_defaults <<'EOF'
2       threads              --threads -1
EOF
render_cmd=(--log-level warn render --task PushCube)
render_defaults=(--seed 1 --out work/frame.png)
run_table render_cmd render_defaults <<'EOF'
2       seed                 --seed -1
EOF
video_cmd=(video --task PushCube)
video_defaults=(--seed 1 --out work/video.mp4)
run_table video_cmd video_defaults <<'EOF'
'2|3'   precious/results     --out precious/results
EOF

# ---- flow, demos, replay: folders where a file is needed; an existing dataset is kept ----
flow_cmd=(flow work/img.ppm work/img.ppm)
flow_defaults=(--out work/flow.flo)
run_table flow_cmd flow_defaults <<'EOF'
2       precious/results     --config precious/results
EOF
demos_cmd=(demos --task PushCube --no-rgb)
demos_defaults=(--episodes 1 --out work/demos)
run_table demos_cmd demos_defaults <<'EOF'
2       precious/results     --world precious/results
2       --force              --out $demos
EOF
run_table none none <<'EOF'
2       precious/results     replay precious/results
EOF

# ---- nothing written into the precious folder, nor beside it (default output paths) ----
after=$(snapshot precious)
if [ "$after" != "$before" ]; then
  while read -r path; do
    fail "precious/${path#./} was added, changed or removed by the cases above"
  done < <(diff <(echo "$before") <(echo "$after") | sed -n 's/^[<>] [0-9a-f]*  //p' | sort -u)
fi
stray=$(find . -mindepth 1 -maxdepth 1 ! -name precious ! -name work)
[ -z "$stray" ] || fail "the cases wrote beside the precious folder: ${stray//$'\n'/ }"

echo "cli fuzz: $cli_failures failures in $cli_cases cases, $SECONDS s"
[ "$cli_failures" -eq 0 ] || exit 1
