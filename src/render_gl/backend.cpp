#include <map>
#include <mutex>

#include <splatcast/core/log.h>
#include <splatcast/render_gl/gl_renderer.h>

namespace splatcast::render_gl {
namespace {

// Why "auto" found no usable GL, per platform and device. The machine does not grow a GPU while
// the process runs, so a server with many avatars probes (and warns) once, not once per avatar.
struct AutoProbes {
  std::mutex mutex;
  std::map<std::pair<std::string, int>, std::string> unavailable;
};

AutoProbes& Probes() {
  static AutoProbes probes;
  return probes;
}

}  // namespace

Result<Backend> CreateRenderer(std::string_view backend, const render::CpuRendererOptions& cpu_options,
                               const GlRendererOptions& gl_options) {
  Backend b;
  if (backend == "cpu") {
    b.renderer = render::CreateCpuRenderer(cpu_options);
    b.name = "cpu";
    return b;
  }
  if (backend != "gl" && backend != "auto")
    return Unexpected(ErrorCode::kInvalidArgument,
                      "render: unknown renderer '" + std::string(backend) + "' (auto, gl, cpu)");
  GlRendererOptions options = gl_options;
  options.hardware_only = gl_options.hardware_only || backend == "auto";
  const std::pair<std::string, int> probe{options.platform, options.device};
  std::unique_lock lock(Probes().mutex, std::defer_lock);
  if (backend == "auto") {
    lock.lock();
    if (auto it = Probes().unavailable.find(probe); it != Probes().unavailable.end()) {
      b.fallback_reason = it->second;
      b.renderer = render::CreateCpuRenderer(cpu_options);
      b.name = "cpu";
      return b;
    }
  }
  auto gl = GlRenderer::Create(options);
  if (gl) {
    b.gl = gl->get();
    b.renderer = std::move(*gl);
    b.name = "gl";
    return b;
  }
  if (backend == "gl") return Unexpected(gl.error());
  b.fallback_reason = gl.error().message;
  if (b.fallback_reason.find("software rasterizer") != std::string::npos)
    b.fallback_reason += "; --renderer gl forces it";
  SPLATCAST_LOG_WARN("render", "renderer auto: GL unavailable, using the CPU renderer ({})",
                     b.fallback_reason);
  Probes().unavailable[probe] = b.fallback_reason;
  b.renderer = render::CreateCpuRenderer(cpu_options);
  b.name = "cpu";
  return b;
}

}  // namespace splatcast::render_gl
