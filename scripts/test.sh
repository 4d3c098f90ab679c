#!/usr/bin/env bash
# Builds mtpbench (release preset) and runs the whole test suite with ctest.
# Usage: bash scripts/test.sh [extra ctest args]   (e.g. -LE slow, -L egl, -R Physics)
# With CI=true warnings are errors (-DMTP_WERROR=ON).
set -euo pipefail
cd "$(dirname "$0")/.."
# shellcheck source=pin-kernels.sh
source scripts/pin-kernels.sh
bash scripts/install-deps.sh
# Only CI forces the option, so a developer's own -DMTP_WERROR choice in build/release stays.
werror=()
if [[ ${CI:-} == true ]]; then werror=(-DMTP_WERROR=ON); fi
cmake --preset release "${werror[@]}" >/dev/null
cmake --build --preset release -j"$(nproc)"
ctest --preset release -j"$(nproc)" --timeout 900 "$@"
