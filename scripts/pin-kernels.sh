# Sourced by the run and test scripts: the same numerical kernels on every x86-64 machine with
# AVX2, so that a rerun elsewhere gives the same records (README "Reproducing records on another
# machine"). OpenBLAS picks its kernels by CPU at load time (Haswell here, SkylakeX on an
# AVX-512 Intel) and ATen its vector width; either changes the summation order, and trained
# weights differ in their last bits after a few steps. A value already set is kept.
if grep -qw avx2 /proc/cpuinfo 2>/dev/null; then
  export OPENBLAS_CORETYPE="${OPENBLAS_CORETYPE:-Haswell}"
  export ATEN_CPU_CAPABILITY="${ATEN_CPU_CAPABILITY:-avx2}"
fi
