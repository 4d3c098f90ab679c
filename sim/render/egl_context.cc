#include "sim/render/egl_context.h"

#include <epoxy/egl.h>
#include <epoxy/gl.h>

#include <cstdlib>
#include <cstring>
#include <vector>

#include "common/error.h"

namespace mtp::sim {
namespace {

std::string ErrorName(EGLint e) {
  switch (e) {
    case EGL_SUCCESS:
      return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED:
      return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS:
      return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC:
      return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE:
      return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG:
      return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT:
      return "EGL_BAD_CONTEXT";
    case EGL_BAD_DISPLAY:
      return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH:
      return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER:
      return "EGL_BAD_PARAMETER";
    default:
      return Msg("EGL error 0x", std::hex, e);
  }
}

bool HasExtension(const char* list, const char* ext) {
  if (!list) return false;
  const size_t n = std::strlen(ext);
  for (const char* p = list; (p = std::strstr(p, ext)) != nullptr; p += n)
    if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
  return false;
}

struct Device {
  EGLDeviceEXT handle = nullptr;
  std::string extensions;
  bool nvidia = false, software = false;
};

// Enumerates EGL devices; empty when the client lacks the device extensions.
std::vector<Device> QueryDevices() {
  std::vector<Device> out;
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (!HasExtension(client, "EGL_EXT_device_enumeration") &&
      !HasExtension(client, "EGL_EXT_device_base"))
    return out;
  if (!HasExtension(client, "EGL_EXT_platform_device")) return out;
  EGLint n = 0;
  if (!eglQueryDevicesEXT(0, nullptr, &n) || n <= 0) return out;
  std::vector<EGLDeviceEXT> handles(n);
  eglQueryDevicesEXT(n, handles.data(), &n);
  for (EGLint i = 0; i < n; ++i) {
    Device d;
    d.handle = handles[i];
    const char* ext = eglQueryDeviceStringEXT(handles[i], EGL_EXTENSIONS);
    d.extensions = ext ? ext : "";
    d.nvidia = HasExtension(ext, "EGL_NV_device_cuda");
    d.software = HasExtension(ext, "EGL_MESA_device_software");
    out.push_back(d);
  }
  return out;
}

}  // namespace

EglContext::EglContext(const std::string& requested) {
  // Mesa llvmpipe rasterizes in the calling thread unless LP_NUM_THREADS says otherwise: at the
  // policy camera's 128 px, handing each small frame to a thread per core costs more than it
  // saves (2-core machine: 0.65 against 0.86 ms per 128 px frame; 512 px frames are 1.9x slower
  // in-thread; docs/render.md, "In-thread by default"). Mesa reads the variable once, when the
  // process first initialises the software device; the output is the same for any thread count.
  // An LP_NUM_THREADS set by the user is left as it is.
  setenv("LP_NUM_THREADS", "0", /*overwrite=*/0);
  std::string device = requested;
  if (const char* env = std::getenv("MTP_EGL_DEVICE"); env && *env) device = env;
  const bool numeric =
      !device.empty() && device.find_first_not_of("0123456789") == std::string::npos;
  if (device != "auto" && device != "nvidia" && device != "software" && device != "none" &&
      device != "surfaceless" && !numeric)
    throw InputError(Msg("EGL device '", device,
                         "' is unknown (use auto, nvidia, software, surfaceless, none or a device "
                         "index)"));
  if (!epoxy_has_egl()) throw SystemError("no EGL device: libEGL could not be loaded");

  const std::vector<Device> devices =
      device == "none" || device == "surfaceless" ? std::vector<Device>{} : QueryDevices();
  EGLDisplay display = EGL_NO_DISPLAY;
  std::string where;
  if (devices.empty()) {
    if (device != "auto" && device != "surfaceless")
      throw SystemError(Msg("no EGL device found (requested '", device,
                            "'; the EGL device platform reports none)"));
    // Fallback: Mesa's surfaceless platform renders without any device node.
    const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    if (HasExtension(client, "EGL_MESA_platform_surfaceless"))
      display =
          eglGetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    if (display == EGL_NO_DISPLAY || !eglInitialize(display, nullptr, nullptr))
      throw SystemError(
          "no EGL device found (EGL device platform reports none, surfaceless Mesa platform "
          "unavailable)");
    where = device == "surfaceless"
                ? "EGL_PLATFORM_SURFACELESS_MESA (requested)"
                : "EGL_PLATFORM_SURFACELESS_MESA (the device platform reported no device)";
  } else {
    int index = -1;
    if (numeric) {
      index = std::atoi(device.c_str());
      if (index >= static_cast<int>(devices.size()))
        throw SystemError(Msg("EGL device ", index, " requested but only ", devices.size(),
                              " EGL device(s) exist"));
    } else {
      for (size_t i = 0; i < devices.size() && index < 0; ++i)
        if (devices[i].nvidia && device != "software") index = static_cast<int>(i);
      for (size_t i = 0; i < devices.size() && index < 0; ++i)
        if (devices[i].software && device != "nvidia") index = static_cast<int>(i);
      if (index < 0 && device == "auto") index = 0;
      if (index < 0)
        throw SystemError(Msg("no ", device == "nvidia" ? "NVIDIA" : "Mesa software",
                              " EGL device among the ", devices.size(), " found"));
    }
    const Device& d = devices[index];
    display = eglGetPlatformDisplayEXT(EGL_PLATFORM_DEVICE_EXT, d.handle, nullptr);
    if (display == EGL_NO_DISPLAY || !eglInitialize(display, nullptr, nullptr))
      throw SystemError(
          Msg("EGL device ", index, " cannot be initialised: ", ErrorName(eglGetError())));
    where = Msg("EGL device ", index, " (",
                d.nvidia     ? "NVIDIA"
                : d.software ? "Mesa software"
                             : "other",
                ")");
  }
  display_ = display;

  if (!eglBindAPI(EGL_OPENGL_API))
    throw SystemError(Msg("EGL on ", where, " has no desktop OpenGL: ", ErrorName(eglGetError())));
  // Configless + surfaceless: no pbuffer is ever created; all drawing goes to FBOs.
  const char* dpy_ext = eglQueryString(display, EGL_EXTENSIONS);
  if (!HasExtension(dpy_ext, "EGL_KHR_surfaceless_context"))
    throw SystemError(Msg("EGL on ", where, " lacks EGL_KHR_surfaceless_context"));
  EGLConfig config = EGL_NO_CONFIG_KHR;
  if (!HasExtension(dpy_ext, "EGL_KHR_no_config_context") &&
      !HasExtension(dpy_ext, "EGL_MESA_configless_context")) {
    const EGLint attribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
    EGLint n = 0;
    if (!eglChooseConfig(display, attribs, &config, 1, &n) || n < 1)
      throw SystemError(Msg("EGL on ", where, " has no OpenGL config"));
  }
  const EGLint ctx_attribs[] = {EGL_CONTEXT_MAJOR_VERSION,
                                3,
                                EGL_CONTEXT_MINOR_VERSION,
                                3,
                                EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                EGL_NONE};
  EGLContext ctx = eglCreateContext(display, config, EGL_NO_CONTEXT, ctx_attribs);
  if (ctx == EGL_NO_CONTEXT)
    throw SystemError(
        Msg("cannot create an OpenGL 3.3 core context on ", where, ": ", ErrorName(eglGetError())));
  context_ = ctx;
  MakeCurrent();
  description_ = Msg(where, ": ", reinterpret_cast<const char*>(glGetString(GL_RENDERER)),
                     ", OpenGL ", reinterpret_cast<const char*>(glGetString(GL_VERSION)));
}

EglContext::~EglContext() {
  if (context_) {
    if (eglGetCurrentContext() == context_)
      eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(display_, context_);
  }
  // The display is not terminated: EGL displays are shared per device within a process, and
  // terminating would pull the rug from under other live contexts on the same device.
}

void EglContext::MakeCurrent() {
  if (eglGetCurrentContext() == context_) return;
  if (!eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_))
    throw SystemError(Msg("eglMakeCurrent failed: ", ErrorName(eglGetError())));
}

}  // namespace mtp::sim
