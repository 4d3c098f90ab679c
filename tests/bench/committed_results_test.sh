#!/usr/bin/env bash
# The committed results still read with this build: for every suite file under configs/suites
# whose results folder (results/<name>) holds records, the plan (with an empty store, as on a
# fresh clone) keeps every record (no record is redone, the cells to evaluate are exactly the
# ones without a record), and the committed tables are those `mtpbench tables` makes from the
# records again, byte for byte.
set -u
bin="$1"
root="$(cd "$(dirname "$0")/../.." && pwd)"
# shellcheck source-path=SCRIPTDIR source=cli_lib.sh
source "$(dirname "$0")/cli_lib.sh"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
CLI_KEEP_GOING=1
checked=0
while IFS= read -r suite; do
  name=$(sed -n 's/^name: *//p' "$suite" | head -1)
  out="$root/results/$name"
  records=$(find "$out/records" -maxdepth 1 -name '*.json' 2>/dev/null | wc -l)
  [ "$records" -gt 0 ] || continue
  checked=$((checked + 1))
  log="$tmp/$name.plan"
  if ! "$bin" suite "$suite" --plan --out "$out" --store "$tmp/store" --no-progress >"$log" 2>&1; then
    fail "$name: --plan failed: $(tail -1 "$log")"
    continue
  fi
  grep -q "is redone" "$log" && fail "$name: a committed record is redone: $(grep -m1 "is redone" "$log")"
  read -r todo total < <(sed -n 's/^ *evaluate *\([0-9]*\) of \([0-9]*\) cells.*/\1 \2/p' "$log")
  [ -n "${total:-}" ] || { fail "$name: the plan has no 'evaluate' line"; continue; }
  [ "$todo" -eq $((total - records)) ] ||
    fail "$name: $records records of $total cells, yet $todo cells to evaluate"
  [ -f "$out/tables.md" ] && [ "$todo" -eq 0 ] || continue
  cp -r "$out" "$tmp/$name"
  rm -rf "$tmp/$name/tables.md" "$tmp/$name/tables" "$tmp/$name/plots"
  if ! "$bin" tables --results "$tmp/$name" >"$tmp/$name.tables" 2>&1; then
    fail "$name: tables failed: $(tail -1 "$tmp/$name.tables")"
    continue
  fi
  diff -q "$out/tables.md" "$tmp/$name/tables.md" >/dev/null || fail "$name: tables.md differs from its records' tables"
  for f in "$out"/tables/*; do
    diff -q "$f" "$tmp/$name/tables/$(basename "$f")" >/dev/null 2>&1 || fail "$name: tables/$(basename "$f") differs"
  done
done < <(find "$root/configs/suites" -name '*.yaml' | sort)
[ "$checked" -gt 0 ] || fail "no committed results were found under $root/results"
echo "checked the results of $checked suites"
[ "$cli_failures" -eq 0 ] || exit 1
