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
};

// Reads the facts now (the BLAS entry reflects the libraries mapped into this process).
MachineInfo CurrentMachine();

// The real path of the BLAS library whose dgemm_ this process calls (dlsym + dladdr; else the
// first BLAS in /proc/self/maps), or "none loaded".
std::string LoadedBlas();

}  // namespace mtp
