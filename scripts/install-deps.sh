#!/usr/bin/env bash
# Installs every Debian 12 package that mtpbench's build, tests and benchmarks need.
# Non-interactive and idempotent: when everything is present it only checks and returns.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config git ccache python3
  clang-format
  libeigen3-dev libbullet-dev
  liburdfdom-dev liborocos-kdl-dev libkdl-parser-dev
  libopencv-dev libopencv-contrib-dev
  libassimp-dev
  libegl-dev libgl-dev libegl-mesa0 libgl1-mesa-dri libepoxy-dev
  libhdf5-dev
  # minizip: checkpoints are zip archives whose CRCs libtorch does not check (policy/checkpoint.cc).
  libminizip-dev
  libtorch-dev
  # libtorch calls whatever libblas.so.3 the system provides; without OpenBLAS that is the
  # reference BLAS (one quick U-Net call 4.33 ms instead of 1.11 ms; README "Latest measured numbers").
  libopenblas0-openmp
  gnuplot-nox
  libyaml-cpp-dev libcli11-dev libspdlog-dev nlohmann-json3-dev
  libbenchmark-dev libgtest-dev libgmock-dev
  # Test tools: h5py and pytest (datasets opened as ManiSkill's loaders open them), ffprobe
  # (videos are H.264).
  python3-h5py python3-pytest ffmpeg
  # The Python module (python/): pybind11 against Debian's python3 and numpy.
  pybind11-dev python3-pybind11 python3-dev python3-numpy
  # The example that trains a policy elsewhere and exports it as TorchScript
  # (examples/python/train_torchscript_policy.py, tests/python/test_torchscript.py): torch 1.13,
  # the build's libtorch version, for Debian's python3.
  python3-torch
  # OpenMPI: `mpirun -np N mtpbench suite ...` spreads a suite's jobs over processes (optional).
  libopenmpi-dev openmpi-bin
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if ((${#missing[@]} == 0)); then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "install-deps: done"
