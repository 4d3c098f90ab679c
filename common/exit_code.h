// The exit code of an error and the line that reports it, in one place for the CLI and the MPI
// ranks of a suite.
#pragma once

#include <cstdio>
#include <exception>
#include <string>

#include "common/error.h"

namespace mtp {

// 2 bad input (InputError), 3 the outside world (SystemError), 1 anything else.
inline int ExitCodeOf(const std::exception& e) {
  if (dynamic_cast<const InputError*>(&e)) return 2;
  if (dynamic_cast<const SystemError*>(&e)) return 3;
  return 1;
}

// The one line an error leaves on stderr: "error: MESSAGE".
inline void PrintError(const std::string& message) {
  std::fprintf(stderr, "error: %s\n", message.c_str());
}

}  // namespace mtp
