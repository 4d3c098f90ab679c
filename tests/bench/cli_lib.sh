# shellcheck shell=bash
# Sourced by the CLI tests (tests/bench/*_test.sh): the one-line-error check of the mtpbench
# binary, failure reporting, and a snapshot of a folder's files.
#
#   bin="$1"                                   # the mtpbench binary (expect_error runs "$bin")
#   # shellcheck source-path=SCRIPTDIR source=cli_lib.sh
#   source "$(dirname "$0")/cli_lib.sh"
#   expect_error 2 "unknown task 'FlyCube'" suite bad.yaml --out "$tmp/bad"
#   before=$(snapshot "$tmp/store")
#   ...
#   [ "$(snapshot "$tmp/store")" = "$before" ] || fail "the store changed"
#
# Settings, as variables set before the calls:
#   CLI_KEEP_GOING=1  fail prints its line and counts it in cli_failures instead of exiting 1
#                     (the test then ends with: [ "$cli_failures" -eq 0 ] || exit 1)
#   CLI_TIMEOUT=S     expect_error runs the binary under `timeout S`; running longer fails
# Counters: cli_cases (expect_error calls), cli_failures (fail calls). A call inside $(...) or
# a pipeline runs in a subshell and does not count.

cli_cases=0
cli_failures=0

# fail MESSAGE...: prints "FAIL: MESSAGE" on stdout; exits 1 unless CLI_KEEP_GOING is set.
fail() {
  echo "FAIL: $*"
  cli_failures=$((cli_failures + 1))
  [ -n "${CLI_KEEP_GOING:-}" ] || exit 1
}

# expect_error RCS SUBSTRING ARGS...: runs "$bin" ARGS... (stdin from /dev/null, stdout
# dropped) and fails unless its exit code matches the regex RCS (e.g. 2 or "2|3"), its stderr is
# exactly one line and that line contains SUBSTRING (a fixed string; "" = any). The failure is
# one line: "FAIL: ARGS -> exit N: STDERR [what was wanted]", STDERR's line breaks as "\n";
# expect_error then returns 1 (under CLI_KEEP_GOING; otherwise fail exits).
expect_error() {
  local rcs="$1" want="$2"
  shift 2
  cli_cases=$((cli_cases + 1))
  local err rc
  if [ -n "${CLI_TIMEOUT:-}" ]; then
    err=$(timeout -k 5 "$CLI_TIMEOUT" "${bin:?}" "$@" 2>&1 >/dev/null </dev/null)
  else
    err=$("${bin:?}" "$@" 2>&1 >/dev/null </dev/null)
  fi
  rc=$?
  local lines=0 why=()
  [ -z "$err" ] || lines=$(printf '%s\n' "$err" | wc -l)
  if [ -n "${CLI_TIMEOUT:-}" ] && { [ "$rc" -eq 124 ] || [ "$rc" -eq 137 ]; }; then
    why+=("timed out after $CLI_TIMEOUT s")
  elif ! [[ "$rc" =~ ^($rcs)$ ]]; then
    why+=("want exit $rcs")
  fi
  [ "$lines" -eq 1 ] || why+=("want 1 stderr line, got $lines")
  grep -qF -- "$want" <<<"$err" || why+=("stderr lacks '$want'")
  [ "${#why[@]}" -eq 0 ] && return 0
  local shown reasons
  printf -v shown '%q ' "$@"
  printf -v reasons '%s; ' "${why[@]}"
  fail "${shown% } -> exit $rc: ${err//$'\n'/\\n} [${reasons%; }]"
  return 1
}

# snapshot DIR: "sha256  ./path" of every file under DIR (hidden ones too), sorted by path; two
# snapshots compare equal when no file was added, removed or changed.
snapshot() {
  (cd "$1" && find . -type f -print0 | LC_ALL=C sort -z | xargs -0r sha256sum)
}
