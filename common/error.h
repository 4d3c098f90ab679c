// Error tiers:
//   - MTP_CHECK: a broken internal invariant; prints the message and aborts.
//   - InputError: bad user input (config, file contents, action values); the message names the
//     input and what was wrong. The CLI prints it as one line and exits non-zero.
//   - SystemError: the outside world failed (no EGL device, unreadable file); carries the
//     system's own error text.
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
  std::fprintf(stderr, "internal invariant broken: %s (%s:%d) %s\n", cond, file, line,
               msg.c_str());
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

#define MTP_CHECK(cond, ...)                                                          \
  do {                                                                                \
    if (!(cond)) ::mtp::internal::CheckFailed(#cond, __FILE__, __LINE__,              \
                                              ::mtp::internal::Concat("", ##__VA_ARGS__)); \
  } while (0)
