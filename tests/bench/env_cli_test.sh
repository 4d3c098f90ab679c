#!/usr/bin/env bash
# CLI tests of `mtpbench env`: JSON stream shape, determinism, and bad input (NaN/inf action,
# wrong action length, malformed URDF) -> one-line error naming the problem, exit 2, no crash.
# Usage: env_cli_test.sh /path/to/mtpbench
set -u
BIN="$1"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
bin="$BIN"
# shellcheck source-path=SCRIPTDIR source=cli_lib.sh
source "$(dirname "$0")/cli_lib.sh"


# A valid run: 1 + N JSON lines with the documented keys.
printf '0.5,0,0,1\n0,0.3,-0.2,-1\n0,0,0,0\n' >"$TMP/acts.csv"
"$BIN" env --scene default --seed 4 --actions "$TMP/acts.csv" --json >"$TMP/a.jsonl" || fail "valid run failed"
[ "$(wc -l <"$TMP/a.jsonl")" -eq 4 ] || fail "expected 4 JSON lines, got $(wc -l <"$TMP/a.jsonl")"
for key in '"step":3' '"qpos":' '"qvel":' '"tcp_pose":' '"actors":{"cube":'; do
  grep -q -- "$key" "$TMP/a.jsonl" || fail "JSON lacks $key"
done
# Same seed and actions: identical bytes. Another seed: different.
"$BIN" env --scene default --seed 4 --actions "$TMP/acts.csv" --json >"$TMP/b.jsonl" || fail "rerun failed"
cmp -s "$TMP/a.jsonl" "$TMP/b.jsonl" || fail "same seed and actions gave different streams"
"$BIN" env --scene default --seed 5 --actions "$TMP/acts.csv" --json >"$TMP/c.jsonl" || fail "seed 5 failed"
cmp -s "$TMP/a.jsonl" "$TMP/c.jsonl" && fail "different seeds gave the same stream"
"$BIN" env --seed 1 --steps 2 --control-mode pd_joint_delta_pos --json >"$TMP/d.jsonl" || fail "zero-action run failed"
[ "$(wc -l <"$TMP/d.jsonl")" -eq 3 ] || fail "--steps 2 should print 3 lines"

# Bad input.
# Command-line errors that CLI11 finds are bad input too: exit 2, one line; --help exits 0.
expect_error 2 "no-such-option" env --no-such-option
expect_error 2 "steps" env --steps notanumber
"$BIN" env --help >/dev/null 2>&1 || fail "env --help exited non-zero"
printf '0.5,0,0,1\nnan,0,0,1\n' >"$TMP/nan.csv"
expect_error 2 "line 2 value 0 is nan" env --actions "$TMP/nan.csv" --json
printf '0.5,0,inf,1\n' >"$TMP/inf.csv"
expect_error 2 "line 1 value 2 is inf" env --actions "$TMP/inf.csv"
printf '0.5,0,0\n' >"$TMP/short.csv"
expect_error 2 "expected 4 comma-separated values, got 3" env --actions "$TMP/short.csv"
expect_error 2 "expected 8 comma-separated values, got 4" env --actions "$TMP/acts.csv" --control-mode pd_joint_pos
printf '0.5,abc,0,1\n' >"$TMP/text.csv"
expect_error 2 "'abc' is not a number" env --actions "$TMP/text.csv"
expect_error 2 "cannot open" env --actions "$TMP/missing.csv"
printf '<robot name="x"><link name="a"/><joint name="j" type="revolute">' >"$TMP/broken.urdf"
expect_error 2 "$TMP/broken.urdf" env --urdf "$TMP/broken.urdf"
printf '<robot name="x"><link name="a"/></robot>' >"$TMP/one_link.urdf"
expect_error 2 "expected 7 revolute" env --urdf "$TMP/one_link.urdf"
expect_error 2 "unknown control mode" env --control-mode pd_banana
expect_error 2 "unknown scene" env --scene nowhere
echo "env CLI tests passed"
