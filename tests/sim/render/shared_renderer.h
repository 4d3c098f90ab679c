// One renderer for a whole test binary: creating EGL contexts is the slow part.
#pragma once

#include <memory>

#include "sim/render/renderer.h"

namespace mtp::sim {

// The binary's renderer, created on first use (throws SystemError without an EGL device);
// SharedRenderer(1) is a second one, for a test whose two Envs each upload their own scene.
inline Renderer& SharedRenderer(int which = 0) {
  if (which == 1) {
    static std::unique_ptr<Renderer> second = Renderer::Create();
    return *second;
  }
  static std::unique_ptr<Renderer> first = Renderer::Create();
  return *first;
}

}  // namespace mtp::sim
