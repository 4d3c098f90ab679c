// What the microbenchmark binaries share.
#pragma once

#include <cstdlib>
#include <string>

namespace mtp::bench {

// Whether MTP_BENCH_SMOKE is set to anything but "" or "0": the test suite's smoke run, which
// only checks that a benchmark still runs, so each binary shrinks its problem sizes.
inline bool Smoke() {
  const char* s = std::getenv("MTP_BENCH_SMOKE");
  return s != nullptr && *s != '\0' && std::string(s) != "0";
}

}  // namespace mtp::bench
