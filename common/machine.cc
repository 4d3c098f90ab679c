#include "common/machine.h"

#include <dlfcn.h>
#include <malloc.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <thread>

#include "common/error.h"

namespace mtp {

std::string LoadedBlas() {
  // The library that provides dgemm_ to the process's global symbol lookup is the one libtorch
  // calls (several BLAS builds can be mapped at once: OpenBLAS also backs liblapack.so.3).
  if (void* sym = ::dlsym(RTLD_DEFAULT, "dgemm_")) {
    Dl_info info;
    if (::dladdr(sym, &info) != 0 && info.dli_fname != nullptr) {
      std::error_code ec;
      const auto real = std::filesystem::canonical(info.dli_fname, ec);
      return ec ? std::string(info.dli_fname) : real.string();
    }
  }
  std::ifstream maps("/proc/self/maps");
  for (std::string line; std::getline(maps, line);) {
    const auto slash = line.find('/');
    if (slash == std::string::npos) continue;
    const std::string path = line.substr(slash);
    const std::string name = std::filesystem::path(path).filename().string();
    if (name.rfind("libblas.so", 0) == 0 || name.rfind("libopenblas", 0) == 0) return path;
  }
  return "none loaded";
}

// OpenBLAS's name of the kernels it picked at load time (OPENBLAS_CORETYPE overrides it).
std::string BlasCore() {
  using CoreName = char* (*)();
  if (auto fn = reinterpret_cast<CoreName>(::dlsym(RTLD_DEFAULT, "openblas_get_corename")))
    if (const char* name = fn()) return name;
  return "";
}

MachineInfo CurrentMachine() {
  MachineInfo m;
  m.blas_core = BlasCore();
  char host[256] = {0};
  if (::gethostname(host, sizeof host - 1) == 0) m.host = host;
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("model name", 0) == 0) {
      m.cpu = line.substr(line.find(':') + 2);
      break;
    }
  }
  if (m.cpu.empty()) m.cpu = "unknown CPU";
  m.cores = static_cast<int>(std::thread::hardware_concurrency());
  m.blas = LoadedBlas();
  return m;
}

bool KeepLargeAllocationsInHeap() {
  const bool mmap_ok = mallopt(M_MMAP_THRESHOLD, 256 << 20) == 1;
  const bool trim_ok = mallopt(M_TRIM_THRESHOLD, 1 << 30) == 1;
  const bool arena_ok = mallopt(M_ARENA_MAX, 1) == 1;
  return mmap_ok && trim_ok && arena_ok;
}

long AvailableMemoryMb() {
  std::ifstream in("/proc/meminfo");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("MemAvailable:", 0) == 0) return std::atol(line.c_str() + 13) / 1024;
  return 0;
}

void CheckThreads(long threads, const std::string& what) {
  const long cores = std::max(1u, std::thread::hardware_concurrency());
  if (threads < 0) throw InputError(Msg(what, " must be >= 0 (0 = the default), got ", threads));
  if (threads > kMaxThreadsPerCore * cores)
    throw InputError(Msg(what, " ", threads, " is more than ", kMaxThreadsPerCore,
                         " x this machine's ", cores, " cores"));
}

}  // namespace mtp
