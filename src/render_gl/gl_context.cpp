#include "gl_context.h"

#include <dlfcn.h>

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/osmesa.h>

#include <cstring>
#include <map>
#include <mutex>
#include <vector>

#include <splatcast/core/log.h>

namespace splatcast::render_gl {
namespace {

std::string Hex(EGLint e) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "0x%04x", unsigned(e));
  return buf;
}

bool HasWord(const char* list, const char* word) {
  if (!list) return false;
  const size_t n = std::strlen(word);
  for (const char* p = list; (p = std::strstr(p, word)) != nullptr; p += n)
    if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
  return false;
}

// EGL displays are not reference counted: eglTerminate would destroy the contexts of every
// renderer on the same device. One shared, counted initialisation per display handle.
class DisplayRegistry {
 public:
  static DisplayRegistry& Get() {
    static DisplayRegistry* r = new DisplayRegistry;  // never destroyed: outlives every context
    return *r;
  }
  bool Acquire(EGLDisplay d) {
    std::lock_guard lock(mutex_);
    int& count = refs_[d];
    if (count == 0) {
      EGLint major = 0, minor = 0;
      if (!eglInitialize(d, &major, &minor)) {
        refs_.erase(d);
        return false;
      }
    }
    ++count;
    return true;
  }
  void Release(EGLDisplay d) {
    std::lock_guard lock(mutex_);
    auto it = refs_.find(d);
    if (it == refs_.end()) return;
    if (--it->second == 0) {
      eglTerminate(d);
      refs_.erase(it);
    }
  }

 private:
  std::mutex mutex_;
  std::map<EGLDisplay, int> refs_;
};

void* EglProc(const char* name) { return reinterpret_cast<void*>(eglGetProcAddress(name)); }

class EglContext final : public GlContext {
 public:
  ~EglContext() override {
    if (context_ != EGL_NO_CONTEXT) {
      eglBindAPI(EGL_OPENGL_API);
      if (eglGetCurrentContext() == context_)
        eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
      eglDestroyContext(display_, context_);
    }
    if (display_ != EGL_NO_DISPLAY) DisplayRegistry::Get().Release(display_);
  }

  // `label` names the attempt in errors ("egl-device 0", "egl-surfaceless").
  Status Open(EGLDisplay display, const std::string& platform, const std::string& label) {
    platform_ = platform;
    if (display == EGL_NO_DISPLAY)
      return Unexpected(ErrorCode::kUnavailable,
                        label + ": eglGetPlatformDisplayEXT failed (EGL error " + Hex(eglGetError()) + ")");
    if (!DisplayRegistry::Get().Acquire(display))
      return Unexpected(ErrorCode::kUnavailable,
                        label + ": eglInitialize failed (EGL error " + Hex(eglGetError()) + ")");
    display_ = display;
    const char* ext = eglQueryString(display_, EGL_EXTENSIONS);
    if (!HasWord(ext, "EGL_KHR_surfaceless_context"))
      return Unexpected(ErrorCode::kUnavailable, label + ": no EGL_KHR_surfaceless_context");
    if (!HasWord(ext, "EGL_KHR_no_config_context") && !HasWord(ext, "EGL_MESA_configless_context"))
      return Unexpected(ErrorCode::kUnavailable, label + ": no EGL_KHR_no_config_context");
    if (!eglBindAPI(EGL_OPENGL_API))
      return Unexpected(ErrorCode::kUnavailable, label + ": eglBindAPI(EGL_OPENGL_API) failed");
    const EGLint attribs[] = {EGL_CONTEXT_MAJOR_VERSION, 4, EGL_CONTEXT_MINOR_VERSION, 5,
                              EGL_CONTEXT_OPENGL_PROFILE_MASK,
                              EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
    context_ = eglCreateContext(display_, EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, attribs);
    if (context_ == EGL_NO_CONTEXT)
      return Unexpected(ErrorCode::kUnavailable, label + ": no OpenGL 4.5 core context (EGL error " +
                                                     Hex(eglGetError()) + ")");
    SPLATCAST_RETURN_IF_ERROR(MakeCurrent());
    if (auto st = Init(&EglProc); !st) return Unexpected(st.error().WithContext(label));
    description_ = label + ": " + description_;
    return Ok();
  }

  Status MakeCurrent() override {
    // The bound API is per thread (EGL_OPENGL_ES_API on a new one), and eglGetCurrentContext
    // answers for the bound API only.
    eglBindAPI(EGL_OPENGL_API);
    if (eglGetCurrentContext() == context_) return Ok();
    if (!eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_))
      return Unexpected(ErrorCode::kUnavailable,
                        "render_gl: eglMakeCurrent failed (EGL error " + Hex(eglGetError()) +
                            "; is the context current on another thread?)");
    return Ok();
  }
  void Release() override {
    eglBindAPI(EGL_OPENGL_API);
    if (eglGetCurrentContext() == context_)
      eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  }

 private:
  EGLDisplay display_ = EGL_NO_DISPLAY;
  EGLContext context_ = EGL_NO_CONTEXT;
};

Result<std::unique_ptr<GlContext>> OpenEglDevice(int index) {
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (!HasWord(client, "EGL_EXT_platform_device") || !HasWord(client, "EGL_EXT_device_enumeration"))
    return Unexpected(ErrorCode::kUnavailable,
                      "egl-device: the EGL client has no EGL_EXT_platform_device / "
                      "EGL_EXT_device_enumeration (libEGL without a device-capable vendor)");
  auto query_devices =
      reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
  auto query_string = reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(
      eglGetProcAddress("eglQueryDeviceStringEXT"));
  auto get_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (!query_devices || !query_string || !get_display)
    return Unexpected(ErrorCode::kUnavailable, "egl-device: eglQueryDevicesEXT not loadable");
  EGLDeviceEXT devices[16];
  EGLint count = 0;
  if (!query_devices(16, devices, &count) || count == 0)
    return Unexpected(ErrorCode::kUnavailable, "egl-device: eglQueryDevicesEXT found no device");
  // Hardware devices first; Mesa's software device (llvmpipe) last.
  std::vector<int> order;
  for (int pass = 0; pass < 2; ++pass)
    for (int i = 0; i < count; ++i) {
      const bool software = HasWord(query_string(devices[i], EGL_EXTENSIONS), "EGL_MESA_device_software");
      if (software == (pass == 1)) order.push_back(i);
    }
  if (index >= 0) {
    if (index >= count)
      return Unexpected(ErrorCode::kUnavailable, "egl-device: device " + std::to_string(index) +
                                                     " requested, " + std::to_string(count) + " found");
    order = {index};
  }
  std::string errors;
  for (int i : order) {
    const char* dext = query_string(devices[i], EGL_EXTENSIONS);
    const std::string label = "egl-device " + std::to_string(i) + " (" + (dext ? dext : "") + ")";
    auto ctx = std::make_unique<EglContext>();
    auto st = ctx->Open(get_display(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr), "egl-device", label);
    if (st) return std::unique_ptr<GlContext>(std::move(ctx));
    if (!errors.empty()) errors += "; ";
    errors += st.error().message;
  }
  return Unexpected(ErrorCode::kUnavailable, errors);
}

Result<std::unique_ptr<GlContext>> OpenEglSurfaceless() {
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (!HasWord(client, "EGL_MESA_platform_surfaceless"))
    return Unexpected(ErrorCode::kUnavailable,
                      "egl-surfaceless: no EGL_MESA_platform_surfaceless (Mesa's libegl-mesa0 not installed?)");
  auto get_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (!get_display)
    return Unexpected(ErrorCode::kUnavailable, "egl-surfaceless: no eglGetPlatformDisplayEXT");
  auto ctx = std::make_unique<EglContext>();
  SPLATCAST_RETURN_IF_ERROR(ctx->Open(
      get_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr), "egl-surfaceless",
      "egl-surfaceless"));
  return std::unique_ptr<GlContext>(std::move(ctx));
}

// OSMesa through dlopen: the library is optional at run time, and its gl* exports stay local.
class OsMesaContext final : public GlContext {
 public:
  ~OsMesaContext() override {
    if (context_) {
      if (get_current_ && get_current_() == context_) make_current_(nullptr, nullptr, 0, 0, 0);
      destroy_(context_);
    }
    // The library stays loaded: Mesa keeps global state that does not survive dlclose.
  }

  Status Open() {
    platform_ = "osmesa";
    for (const char* name : {"libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so"}) {
      lib_ = dlopen(name, RTLD_NOW | RTLD_LOCAL);
      if (lib_) break;
    }
    if (!lib_)
      return Unexpected(ErrorCode::kUnavailable,
                        "osmesa: libOSMesa.so.8 not found (Debian package libosmesa6)");
    create_ = reinterpret_cast<Create>(dlsym(lib_, "OSMesaCreateContextAttribs"));
    make_current_ = reinterpret_cast<MakeCurrentFn>(dlsym(lib_, "OSMesaMakeCurrent"));
    get_current_ = reinterpret_cast<GetCurrent>(dlsym(lib_, "OSMesaGetCurrentContext"));
    destroy_ = reinterpret_cast<Destroy>(dlsym(lib_, "OSMesaDestroyContext"));
    get_proc_ = reinterpret_cast<GetProc>(dlsym(lib_, "OSMesaGetProcAddress"));
    if (!create_ || !make_current_ || !get_current_ || !destroy_ || !get_proc_)
      return Unexpected(ErrorCode::kUnavailable,
                        "osmesa: libOSMesa lacks OSMesaCreateContextAttribs (Mesa older than 11.2)");
    const int attribs[] = {OSMESA_FORMAT, OSMESA_RGBA, OSMESA_PROFILE, OSMESA_CORE_PROFILE,
                           OSMESA_CONTEXT_MAJOR_VERSION, 4, OSMESA_CONTEXT_MINOR_VERSION, 5, 0};
    context_ = create_(attribs, nullptr);
    if (!context_)
      return Unexpected(ErrorCode::kUnavailable, "osmesa: no OpenGL 4.5 core context");
    SPLATCAST_RETURN_IF_ERROR(MakeCurrent());
    proc_ = get_proc_;
    if (auto st = Init(&OsMesaProc); !st) return Unexpected(st.error().WithContext("osmesa"));
    description_ = "osmesa: " + description_;
    return Ok();
  }

  Status MakeCurrent() override {
    if (get_current_() == context_) return Ok();
    // A 1x1 colour buffer: OSMesa needs one to make a context current; nothing draws into it.
    if (!make_current_(context_, pixel_, GL_UNSIGNED_BYTE, 1, 1))
      return Unexpected(ErrorCode::kUnavailable, "render_gl: OSMesaMakeCurrent failed");
    return Ok();
  }
  void Release() override {
    if (get_current_() == context_) make_current_(nullptr, nullptr, 0, 0, 0);
  }

 private:
  using Create = OSMesaContext (*)(const int*, OSMesaContext);
  using MakeCurrentFn = GLboolean (*)(OSMesaContext, void*, GLenum, GLsizei, GLsizei);
  using GetCurrent = OSMesaContext (*)();
  using Destroy = void (*)(OSMesaContext);
  using GetProc = OSMESAproc (*)(const char*);
  static void* OsMesaProc(const char* name) { return reinterpret_cast<void*>(proc_(name)); }
  static inline GetProc proc_ = nullptr;  // the same function for every context

  void* lib_ = nullptr;
  Create create_ = nullptr;
  MakeCurrentFn make_current_ = nullptr;
  GetCurrent get_current_ = nullptr;
  Destroy destroy_ = nullptr;
  GetProc get_proc_ = nullptr;
  ::OSMesaContext context_ = nullptr;
  unsigned char pixel_[4] = {0, 0, 0, 0};
};

Result<std::unique_ptr<GlContext>> OpenOsMesa() {
  auto ctx = std::make_unique<OsMesaContext>();
  SPLATCAST_RETURN_IF_ERROR(ctx->Open());
  return std::unique_ptr<GlContext>(std::move(ctx));
}

}  // namespace

bool GlContext::HasExtension(const std::string& name) const {
  return extensions_.find(" " + name + " ") != std::string::npos;
}

Status GlContext::Init(GlApi::ProcLoader loader) {
  SPLATCAST_RETURN_IF_ERROR(gl_.Load(loader, platform_));
  GLint major = 0, minor = 0;
  gl_.GetIntegerv(GL_MAJOR_VERSION, &major);
  gl_.GetIntegerv(GL_MINOR_VERSION, &minor);
  const auto* version = reinterpret_cast<const char*>(gl_.GetString(GL_VERSION));
  const auto* renderer = reinterpret_cast<const char*>(gl_.GetString(GL_RENDERER));
  renderer_ = renderer ? renderer : "?";
  description_ = std::string(version ? version : "?") + ", " + renderer_;
  if (major * 10 + minor < 45)
    return Unexpected(ErrorCode::kUnavailable,
                      "OpenGL " + std::to_string(major) + "." + std::to_string(minor) +
                          " (" + description_ + "); 4.5 core is required");
  GLint n = 0;
  gl_.GetIntegerv(GL_NUM_EXTENSIONS, &n);
  extensions_.assign(1, ' ');
  for (GLint i = 0; i < n; ++i) {
    const auto* e = reinterpret_cast<const char*>(gl_.GetStringi(GL_EXTENSIONS, GLuint(i)));
    if (!e) continue;
    extensions_.append(e);
    extensions_.push_back(' ');
  }
  GLint shared = 0, invocations = 0;
  gl_.GetIntegerv(GL_MAX_COMPUTE_SHARED_MEMORY_SIZE, &shared);
  gl_.GetIntegerv(GL_MAX_COMPUTE_WORK_GROUP_INVOCATIONS, &invocations);
  if (shared < 24 * 1024 || invocations < 256)
    return Unexpected(ErrorCode::kUnavailable,
                      "compute limits too small (" + description_ + "): " + std::to_string(shared) +
                          " bytes shared memory, " + std::to_string(invocations) + " invocations");
  return Ok();
}

Result<std::unique_ptr<GlContext>> CreateContext(const ContextOptions& options) {
  const std::string& p = options.platform;
  if (p == "egl-device") return OpenEglDevice(options.device);
  if (p == "egl-surfaceless") return OpenEglSurfaceless();
  if (p == "osmesa") return OpenOsMesa();
  if (p != "auto")
    return Unexpected(ErrorCode::kInvalidArgument,
                      "render_gl: unknown platform '" + p +
                          "' (auto, egl-device, egl-surfaceless, osmesa)");
  std::string errors;
  for (auto open : {+[](int d) { return OpenEglDevice(d); }, +[](int) { return OpenEglSurfaceless(); },
                    +[](int) { return OpenOsMesa(); }}) {
    auto ctx = open(options.device);
    if (ctx) return ctx;
    if (!errors.empty()) errors += "; ";
    errors += ctx.error().message;
  }
  return Unexpected(ErrorCode::kUnavailable, "render_gl: no OpenGL 4.5 context: " + errors);
}

}  // namespace splatcast::render_gl
