#!/usr/bin/env bash
# Checks that every tracked C/C++ file is formatted as .clang-format says; lists the files that
# differ and exits 1 if any does. `bash scripts/check-format.sh --fix` rewrites them instead.
set -euo pipefail
cd "$(dirname "$0")/.."
fix=0
if [[ ${1:-} == --fix ]]; then fix=1; elif [[ $# -gt 0 ]]; then
  echo "check-format: unknown argument '$1' (use --fix or nothing)" >&2
  exit 2
fi
command -v clang-format >/dev/null ||
  { echo "check-format: clang-format is not installed (bash scripts/install-deps.sh)" >&2; exit 2; }

bad=()
while IFS= read -r -d '' f; do
  if ! clang-format --style=file "$f" | cmp -s - "$f"; then
    if ((fix)); then clang-format --style=file -i "$f"; fi
    bad+=("$f")
  fi
done < <(git ls-files -z '*.cc' '*.h' '*.cpp' '*.hpp')

if ((${#bad[@]} == 0)); then
  echo "check-format: all files match .clang-format ($(clang-format --version | head -1))"
  exit 0
fi
if ((fix)); then
  echo "check-format: reformatted ${#bad[@]} file(s): ${bad[*]}"
  exit 0
fi
echo "check-format: ${#bad[@]} file(s) differ from .clang-format (fix: bash scripts/check-format.sh --fix):" >&2
printf '  %s\n' "${bad[@]}" >&2
exit 1
