// A headless OpenGL 4.5 core context: EGL on a device (EGL_EXT_platform_device, no display), EGL
// surfaceless (EGL_MESA_platform_surfaceless), or OSMesa (libOSMesa loaded at run time). No
// window system, no surface: compute shaders write buffers only.
#pragma once

#include <memory>
#include <string>

#include <splatcast/core/result.h>

#include "gl_api.h"

namespace splatcast::render_gl {

struct ContextOptions {
  // "auto" tries egl-device, egl-surfaceless, osmesa in that order.
  std::string platform = "auto";
  int device = -1;  // egl-device: index into eglQueryDevicesEXT; -1 = hardware devices first
};

class GlContext {
 public:
  virtual ~GlContext() = default;
  // Makes the context current on the calling thread (a no-op when it already is).
  virtual Status MakeCurrent() = 0;
  // Releases it from the calling thread, so that another thread can make it current.
  virtual void Release() = 0;

  const GlApi& gl() const { return gl_; }
  // "egl-device", "egl-surfaceless" or "osmesa".
  const std::string& platform() const { return platform_; }
  // e.g. "egl-device 0 (EGL_MESA_device_software): 4.5 (Core Profile) Mesa 22.3.6, llvmpipe ..."
  const std::string& description() const { return description_; }
  // GL_RENDERER, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)" or "NVIDIA H100 80GB HBM3/PCIe/SSE2".
  const std::string& renderer() const { return renderer_; }
  bool HasExtension(const std::string& name) const;

 protected:
  // Loads the entry points and checks the version and compute limits; run with the context
  // current.
  Status Init(GlApi::ProcLoader loader);

  GlApi gl_;
  std::string platform_;
  std::string description_;
  std::string renderer_;
  std::string extensions_;  // space separated, with a leading and trailing space
};

// kUnavailable with one line per platform tried, naming what is missing.
Result<std::unique_ptr<GlContext>> CreateContext(const ContextOptions& options);

}  // namespace splatcast::render_gl
