// The exit code of an error, in one place for the CLI and the MPI ranks of a suite.
#pragma once

#include <exception>

#include "common/error.h"

namespace mtp {

// 2 bad input (InputError), 3 the outside world (SystemError), 1 anything else.
inline int ExitCodeOf(const std::exception& e) {
  if (dynamic_cast<const InputError*>(&e)) return 2;
  if (dynamic_cast<const SystemError*>(&e)) return 3;
  return 1;
}

}  // namespace mtp
