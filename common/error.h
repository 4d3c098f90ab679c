// Error tiers:
//   - MTP_CHECK: a broken internal invariant; prints the message and aborts.
//   - InputError: bad user input (config values, file contents, action values, shapes, NaN);
//     the message names the input and what was wrong. The CLI prints it as one line and exits 2.
//   - SystemError: the outside world failed (no EGL device, no gnuplot, disk full, a write or
//     rename that failed); carries the system's own error text. The CLI exits 3.
// Files: a missing or unreadable input file (one the user named, or one a named folder or
// config leads to: a dataset, checkpoint, config, mesh, record, flow file) is an InputError;
// failing to create or write a file is a SystemError.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <stdexcept>
#include <string>

namespace mtp {

class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class SystemError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

namespace internal {
[[noreturn]] inline void CheckFailed(const char* cond, const char* file, int line,
                                     const std::string& msg) {
  std::fprintf(stderr, "internal invariant broken: %s (%s:%d) %s\n", cond, file, line, msg.c_str());
  std::abort();
}

template <typename... Args>
std::string Concat(const Args&... args) {
  std::ostringstream os;
  (os << ... << args);
  return os.str();
}
}  // namespace internal

// Builds a message from streamable pieces: Msg("key '", k, "' must be > 0, got ", v).
template <typename... Args>
std::string Msg(const Args&... args) {
  return internal::Concat(args...);
}

}  // namespace mtp

#define MTP_CHECK(cond, ...)                                                    \
  do {                                                                          \
    if (!(cond))                                                                \
      ::mtp::internal::CheckFailed(#cond, __FILE__, __LINE__,                   \
                                   ::mtp::internal::Concat("", ##__VA_ARGS__)); \
  } while (0)
