#!/usr/bin/env bash
# `cmake --install` and find_package(mtpbench) ($1 = the built mtpbench binary; its build folder
# is installed): the install holds the binary, headers, libraries, assets and configs, and
# tests/cmake_consumer, configured against that prefix alone, builds, links (mtp_tasks,
# mtp_policy with libtorch) and runs from the installed assets (MTP_ROOT = share/mtpbench),
# stepping PushCube to the rewards `mtpbench env` prints for the same seed, bit for bit.
set -u
bin="$1"
build=$(cd "$(dirname "$bin")/.." && pwd)
src=$(cd "$(dirname "$0")/../.." && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# shellcheck source-path=SCRIPTDIR source=cli_lib.sh
source "$(dirname "$0")/cli_lib.sh"

cmake --install "$build" --prefix "$tmp/prefix" >"$tmp/install.log" 2>&1 ||
  { cat "$tmp/install.log"; fail "cmake --install failed"; }
for f in bin/mtpbench include/mtpbench/tasks/env.h include/mtpbench/policy/registry.h \
  lib/mtpbench/libmtp_tasks.a lib/cmake/mtpbench/mtpbenchConfig.cmake \
  share/mtpbench/assets share/mtpbench/configs/presets/cpu.yaml; do
  [ -e "$tmp/prefix/$f" ] || fail "the install lacks $f"
done
"$tmp/prefix/bin/mtpbench" --version | grep -q "^mtpbench " || fail "the installed mtpbench does not run"

generator=()
command -v ninja >/dev/null && generator=(-G Ninja)
cmake -S "$src/tests/cmake_consumer" -B "$tmp/consumer" "${generator[@]}" \
  -DCMAKE_PREFIX_PATH="$tmp/prefix" -DCMAKE_BUILD_TYPE=Release >"$tmp/configure.log" 2>&1 ||
  { cat "$tmp/configure.log"; fail "find_package(mtpbench) failed"; }
cmake --build "$tmp/consumer" >"$tmp/build.log" 2>&1 || { cat "$tmp/build.log"; fail "the consumer did not build"; }
MTP_ROOT="$tmp/prefix/share/mtpbench" "$tmp/consumer/consumer" >"$tmp/out.txt" 2>&1 ||
  { cat "$tmp/out.txt"; fail "the consumer failed"; }
grep -q "^policy mtp$" "$tmp/out.txt" || fail "the consumer lists no policy mtp"
"$bin" --log-level warn env --task PushCube --seed 3 --steps 5 --json >"$tmp/env.jsonl" ||
  fail "mtpbench env failed"
/usr/bin/python3 - "$tmp/out.txt" "$tmp/env.jsonl" <<'PY' || fail "consumer rewards differ from mtpbench env's"
import json, sys
mine = [float(l.split()[1]) for l in open(sys.argv[1]) if l.startswith("reward ")]
cli = [json.loads(l)["reward"] for l in open(sys.argv[2]) if l.strip()]
cli = cli[-5:]  # the steps after the reset line
assert len(mine) == 5 and mine == cli, (mine, cli)
PY
echo "cmake consumer: install, find_package, build and run OK"
