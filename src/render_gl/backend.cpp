#include <splatcast/core/log.h>
#include <splatcast/render_gl/gl_renderer.h>

namespace splatcast::render_gl {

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
  auto gl = GlRenderer::Create(gl_options);
  if (gl && (backend == "gl" || !(*gl)->IsSoftware())) {
    b.gl = gl->get();
    b.renderer = std::move(*gl);
    b.name = "gl";
    return b;
  }
  if (!gl && backend == "gl") return Unexpected(gl.error());
  b.fallback_reason = gl ? "the only OpenGL is a software rasterizer (" + (*gl)->description() +
                               "), slower than the CPU renderer; --renderer gl forces it"
                         : gl.error().message;
  SPLATCAST_LOG_WARN("render", "renderer auto: GL unavailable, using the CPU renderer ({})",
                     b.fallback_reason);
  b.renderer = render::CreateCpuRenderer(cpu_options);
  b.name = "cpu";
  return b;
}

}  // namespace splatcast::render_gl
