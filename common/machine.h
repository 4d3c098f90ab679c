// Facts about the machine a run happened on, for run records and benchmark contexts: host name,
// CPU model, core count, and which BLAS library the process has loaded (libtorch calls whatever
// libblas.so.3 the system provides, and the reference BLAS is ~6x slower than OpenBLAS).
#pragma once

#include <string>

namespace mtp {

struct MachineInfo {
  std::string host;  // gethostname()
  std::string cpu;   // /proc/cpuinfo "model name"
  int cores = 0;     // std::thread::hardware_concurrency()
  std::string blas;  // the BLAS library libtorch calls (LoadedBlas())
  // The kernel set that BLAS chose for this CPU (OpenBLAS's openblas_get_corename(): "Haswell",
  // "Zen", "SkylakeX", ...; "" for another BLAS). Kernels sum in different orders, so weights
  // trained under two core names differ in their last bits (README "Reproducing records").
  std::string blas_core;
};

// Reads the facts now (the BLAS entry reflects the libraries mapped into this process).
MachineInfo CurrentMachine();

// The real path of the BLAS library whose dgemm_ this process calls (dlsym + dladdr; else the
// first BLAS in /proc/self/maps), or "none loaded".
std::string LoadedBlas();

// Keeps large blocks in the process's heap: glibc serves every allocation above its mmap
// threshold (at most 32 MB dynamically) with a fresh mmap and returns it with munmap, and trims
// the heap's top once 2x that is free. libtorch's activations and gradients of a training step
// are such blocks (MTP's batch of 32 x 8 flows: 30-70 MB), so every step faulted in and zeroed
// them again. This sets glibc's mmap threshold to 256 MB and its trim threshold to 1 GB.
// Measured (cpu preset, batch 32, two runs each way): MTP's training step 236-442 -> 104-111 ms,
// FP's 102-172 -> 53 ms; the same losses and checkpoint tensors (docs/policy.md).
// It also keeps every thread on the one main heap (M_ARENA_MAX 1): a thread of its own (a suite's
// job worker) gets an arena of 64 MB heaps, and glibc unmaps such a heap whenever all of it is
// free, whatever the trim threshold, so a step needing more than one heap faulted the rest in
// again every step (an MPI rank training MTP's cross-attention variant: 38 million page faults
// and 210 ms a step against the other rank's 70). Call it before the process starts a thread.
// Returns false if glibc refused a setting (the process then runs with glibc's defaults).
bool KeepLargeAllocationsInHeap();

// The memory this machine has available now (MemAvailable of /proc/meminfo), in MB; 0 if unknown.
long AvailableMemoryMb();

// The most threads a run may ask for per core of this machine: beyond it every thread waits for
// a core (a 1 s job measured 143 s at 1000 threads on 2 cores).
inline constexpr int kMaxThreadsPerCore = 4;
// InputError naming `what` unless 0 <= threads <= kMaxThreadsPerCore x this machine's cores
// (0 = the default).
void CheckThreads(long threads, const std::string& what);

}  // namespace mtp
