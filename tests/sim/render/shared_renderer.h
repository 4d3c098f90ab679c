// One renderer for a whole test binary: creating EGL contexts is the slow part.
#pragma once

#include <memory>

#include "sim/render/renderer.h"

namespace mtp::sim {

// The binary's renderer, created on first use (throws SystemError without an EGL device).
inline Renderer& SharedRenderer() {
  static std::unique_ptr<Renderer> r = Renderer::Create();
  return *r;
}

}  // namespace mtp::sim
