#!/usr/bin/env bash
# CLI checks of `mtpbench demos` / `mtpbench replay`: exit codes and one-line errors.
# Usage: tasks_cli_test.sh /path/to/mtpbench
set -u
BIN="$1"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
fail=0
bin="$BIN"
CLI_KEEP_GOING=1  # every check runs; the end reports them all
# shellcheck source-path=SCRIPTDIR source=cli_lib.sh
source "$(dirname "$0")/cli_lib.sh"


# Unknown task: one line naming the known tasks, as `demos --help` lists them.
tasks=$("$BIN" demos --help | sed -n 's/.*task name: \([A-Za-z, ]*[A-Za-z]\).*/\1/p')
[[ "$tasks" == *PushCube* ]] || { echo "FAIL: demos --help lists no tasks"; fail=1; }
expect_error 2 "known tasks: $tasks" \
  demos --task PushCubes --episodes 1 --out "$TMP/x" --no-rgb
expect_error 2 "seed-start" demos --task PushCube --episodes 1 --out "$TMP/x" --seed-start 10000 --no-rgb

# --world: a missing file and a bad world field are named; the measurement reports its world; a
# dataset made in it records it (physics_yaml) and replays in it.
expect_error 2 "$TMP/w.yaml" \
  demos --task PushCube --episodes 1 --out "$TMP/x" --no-rgb --world "$TMP/w.yaml"
echo "finger_patch_radius: -1" >"$TMP/w.yaml"
expect_error 2 "finger_patch_radius" demos --task PushCube --measure 1 --world "$TMP/w.yaml"
echo "finger_patch_radius: 0.1" >"$TMP/w.yaml"
if ! "$BIN" demos --task PushCube --measure 2 --world "$TMP/w.yaml" >"$TMP/out" 2>"$TMP/err" ||
   ! grep -q '"world":"'"$TMP/w.yaml"'"' "$TMP/out"; then
  echo "FAIL: demos --measure --world"; cat "$TMP/out" "$TMP/err"; fail=1
fi
if ! "$BIN" demos --task PushCube --episodes 1 --out "$TMP/dw" --no-rgb --world "$TMP/w.yaml" \
  >/dev/null 2>"$TMP/err" || ! grep -q 'finger_patch_radius: 0.1' "$TMP"/dw/*.json ||
  ! "$BIN" replay "$TMP"/dw/*.h5 >"$TMP/out" 2>>"$TMP/err" ||
  ! grep -q '"max_state_deviation":0.0' "$TMP/out"; then
  echo "FAIL: demos --world dataset"; cat "$TMP/out" "$TMP/err"; fail=1
fi

# A small dataset (no images, so no EGL needed), then replay it.
if ! "$BIN" demos --task PushCube --episodes 2 --out "$TMP/d" --no-rgb >"$TMP/out" 2>"$TMP/err"; then
  echo "FAIL: demos"; cat "$TMP/err"; fail=1
fi
H5="$TMP/d/trajectory.rgb.pd_ee_delta_pos.bullet.h5"
[[ -f "$H5" && -f "${H5%.h5}.json" ]] || { echo "FAIL: dataset files missing"; fail=1; }
ls -a "$TMP/d" | grep -q tmp && { echo "FAIL: temporary file left behind"; fail=1; }
if ! "$BIN" replay "$H5" >"$TMP/out" 2>"$TMP/err"; then echo "FAIL: replay"; cat "$TMP/err"; fail=1; fi
grep -q '"max_state_deviation":0.0' "$TMP/out" || { echo "FAIL: replay deviation"; cat "$TMP/out"; fail=1; }
grep -q '"success_reproduced":2' "$TMP/out" || { echo "FAIL: replay success"; cat "$TMP/out"; fail=1; }

# Existing output folder: never overwritten without --force.
before=$(md5sum "$H5")
expect_error 2 "use --force" demos --task PushCube --episodes 1 --out "$TMP/d" --no-rgb
[[ "$(md5sum "$H5")" == "$before" ]] || { echo "FAIL: dataset changed without --force"; fail=1; }
"$BIN" demos --task PushCube --episodes 1 --out "$TMP/d" --no-rgb --force >/dev/null 2>&1 \
  || { echo "FAIL: --force"; fail=1; }

# Dataset of another task / control mode.
expect_error 2 "task 'PushCube', expected 'PullCube'" replay "$H5" --task PullCube
expect_error 2 "control mode 'pd_ee_delta_pos', expected 'pd_ee_delta_pose'" \
  replay "$H5" --control-mode pd_ee_delta_pose
expect_error 2 "unknown task" replay "$H5" --task Nope

# Truncated and corrupt files.
mkdir -p "$TMP/t"
cp "${H5%.h5}.json" "$TMP/t/trajectory.rgb.pd_ee_delta_pos.bullet.json"
head -c 3000 "$H5" >"$TMP/t/trajectory.rgb.pd_ee_delta_pos.bullet.h5"
expect_error 2 "dataset '$TMP/t/" replay "$TMP/t/trajectory.rgb.pd_ee_delta_pos.bullet.h5"
head -c 4096 /dev/urandom >"$TMP/t/trajectory.rgb.pd_ee_delta_pos.bullet.h5"
expect_error 2 "not an HDF5 file" replay "$TMP/t/trajectory.rgb.pd_ee_delta_pos.bullet.h5"
expect_error 2 "no such file" replay "$TMP/none.h5"

# mtpbench env --task: JSON lines carry success, reward, normalized_reward, flags, goal.
if "$BIN" env --task PullCube --seed 2 --steps 2 --json >"$TMP/env.jsonl" 2>"$TMP/err"; then
  [[ $(wc -l <"$TMP/env.jsonl") -eq 3 ]] || { echo "FAIL: env --task line count"; fail=1; }
  for key in '"success":' '"reward":' '"normalized_reward":' '"flags":{' '"goal":[' '"cube_to_goal_dist":'; do
    grep -qF -- "$key" "$TMP/env.jsonl" || { echo "FAIL: env --task lacks $key"; fail=1; }
  done
else
  echo "FAIL: env --task"; cat "$TMP/err"; fail=1
fi
expect_error 2 "known tasks: PushCube" env --task Pushcube --steps 1

[[ $fail -eq 0 && $cli_failures -eq 0 ]] && echo "tasks CLI tests passed" && exit 0
exit 1
