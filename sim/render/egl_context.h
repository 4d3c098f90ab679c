// A headless OpenGL 3.3 core context on the EGL device platform (no display server, no pbuffer:
// the context is made current surfaceless and draws into framebuffer objects).
//
// Device choice ("auto"): an NVIDIA device (EGL_NV_device_cuda) when present, else Mesa's
// software device (EGL_MESA_device_software, llvmpipe), else the first device that initialises.
// If the device platform reports no device at all, Mesa's surfaceless platform
// (EGL_PLATFORM_SURFACELESS_MESA) is tried as a fallback, and the description says so.
// The environment variable MTP_EGL_DEVICE overrides the requested device; the value "none"
// behaves as a machine without any EGL device (to test the error path).
#pragma once

#include <string>

namespace mtp::sim {

class EglContext {
 public:
  // device: "auto", "nvidia", "software", a device index ("0", "1", ...), "surfaceless" (Mesa's
  // surfaceless platform directly: the fallback path), or "none".
  // Throws SystemError with a one-line reason when no usable device or context exists, and
  // InputError for an unknown device string.
  explicit EglContext(const std::string& device);
  ~EglContext();
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  // Makes the context current on the calling thread (a no-op when it already is).
  void MakeCurrent();
  // e.g. "EGL device 0 (Mesa software, EGL_MESA_device_software): llvmpipe (LLVM 15.0.6, 256
  // bits), OpenGL 4.5 (Core Profile) Mesa 22.3.6".
  const std::string& description() const { return description_; }

 private:
  void* display_ = nullptr;  // EGLDisplay
  void* context_ = nullptr;  // EGLContext
  std::string description_;
};

}  // namespace mtp::sim
