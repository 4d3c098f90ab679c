// What the binary was built from, for run records and dataset metadata.
#pragma once

namespace mtp {

// `git describe --always --dirty` of the source tree at build time ("unknown" outside git).
const char* BuildCommit();

// The project's version (CMake's project(VERSION)), e.g. "0.1.0".
const char* BuildVersion();

}  // namespace mtp
