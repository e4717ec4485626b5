// The OpenGL compute renderer: the CPU tile rasterizer's stages as GLSL 4.50 compute passes
// (preprocess with SH and, for bound avatars, the GaussianAvatars world transform; key
// generation; a stable GPU radix sort; tile ranges; tile blending with the reference's rules),
// in a headless context (EGL device, EGL surfaceless, or OSMesa). Same images as
// render::CreateCpuRenderer up to float rounding (PSNR >= 45 dB, checked in tests).
//
// Threading: not thread-safe; one thread at a time. By default every call makes the context
// current on the calling thread and releases it before returning, so the renderer can be
// created on one thread, fed on another and destroyed on a third. With stay_current the
// context stays current on the last calling thread between calls (saves two eglMakeCurrent per
// frame); then only that thread may use or destroy it, or it calls ReleaseContext() first.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include <splatcast/avatar/avatar.h>
#include <splatcast/core/result.h>
#include <splatcast/render/renderer.h>

namespace splatcast::render_gl {

struct GlRendererOptions {
  // "auto" (egl-device, then egl-surfaceless, then osmesa), or one of them.
  std::string platform = "auto";
  int device = -1;  // egl-device index (eglQueryDevicesEXT order); -1 = hardware devices first
  bool stay_current = false;  // see the threading note above
  // Use GL_KHR_shader_subgroup scans in the sort where the driver has them (not llvmpipe),
  // after a start-up self-test against std::stable_sort.
  bool allow_subgroups = true;
  // Side of the blend tiles (8 or 16): a Gaussian is listed in every blend tile its
  // alpha >= 1/255 ellipse meets (an exact refinement of the reference's 16x16 tiles), and
  // one work group blends one of them. 8: fewer Gaussian-pixel evaluations, more pairs to sort.
  int blend_tile = 8;
  // Fail with kUnavailable (before compiling any shader) when the context is a software
  // rasterizer; what CreateRenderer("auto") uses.
  bool hardware_only = false;
};

class GlRenderer : public render::Renderer {
 public:
  // kUnavailable when no OpenGL 4.5 core context can be created (the message lists what each
  // platform lacked) or a shader does not compile.
  static Result<std::unique_ptr<GlRenderer>> Create(const GlRendererOptions& options = {});
  ~GlRenderer() override;

  // render::Renderer: uploads the cloud and renders it (blocking until the frame is read back).
  std::string_view Name() const override { return name_; }
  Status Render(const scene::GaussianCloud& cloud, const scene::Camera& camera,
                const render::RenderOptions& options, const render::RenderTarget& target) override;
  const render::RenderStats& LastStats() const override { return stats_; }

  // The bound-avatar path: the avatar's local Gaussians, opacity, SH and bindings and the mesh
  // faces are uploaded once; each frame then uploads only the posed vertices, and the face
  // frames and world transform run on the GPU. `avatar` must be bound, `faces` its mesh's
  // (3 * avatar.num_faces() indices) and `num_vertices` the posed mesh's vertex count.
  Status SetAvatar(const avatar::Avatar& avatar, std::span<const int32_t> faces, int num_vertices);
  // Renders the avatar posed by `vertices` (3 * num_vertices floats, e.g.
  // AnimatedAvatar::vertices()). kInvalidArgument without SetAvatar or on a wrong size /
  // non-finite vertex.
  Status RenderAvatar(std::span<const float> vertices, const scene::Camera& camera,
                      const render::RenderOptions& options, const render::RenderTarget& target);

  // Asynchronous form of the two calls above: Submit* queues the frame on the GPU (uploads,
  // dispatches and the copy into the persistently mapped read-back buffer, then a fence) and
  // returns at once; Collect waits for the fence and writes the target (which must stay alive
  // until then). One frame in flight: a Submit while one is pending first collects that one.
  // The CPU can pose the next frame or encode the previous one in between.
  Status SubmitCloud(const scene::GaussianCloud& cloud, const scene::Camera& camera,
                     const render::RenderOptions& options, const render::RenderTarget& target);
  Status SubmitAvatar(std::span<const float> vertices, const scene::Camera& camera,
                      const render::RenderOptions& options, const render::RenderTarget& target);
  Status Collect();

  // The most Gaussians one frame may hold at this SH degree (one shader storage block per
  // attribute array: GL_MAX_SHADER_STORAGE_BLOCK_SIZE, 128 MiB on llvmpipe); larger clouds
  // and avatars fail with kUnavailable.
  int64_t MaxGaussians(int sh_degree) const;
  // True on a software rasterizer (Mesa llvmpipe / softpipe, OSMesa): correct but slower than
  // the CPU renderer, so "auto" does not pick it.
  bool IsSoftware() const;
  // Whether the sort runs on the subgroup path (see GlRendererOptions::allow_subgroups).
  bool UsesSubgroups() const;
  // Runs the start-up self-test of the GPU radix sort (40k keys with duplicates, all 32 bits)
  // on the active path: kInternal when it disagrees with std::stable_sort. For diagnostics.
  Status VerifySort();
  // "egl-device", "egl-surfaceless" or "osmesa", and the driver's version/renderer strings.
  const std::string& platform() const;
  const std::string& description() const;
  // Releases the context from the calling thread (only needed with stay_current).
  void ReleaseContext();

  class Impl;

 private:
  explicit GlRenderer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
  std::string name_;
  bool stay_current_ = false;
  render::RenderStats stats_;
};

// Backend selection for the server and the CLI.
struct Backend {
  std::unique_ptr<render::Renderer> renderer;
  GlRenderer* gl = nullptr;     // renderer as a GlRenderer when the GL backend was chosen
  std::string name;             // "gl" or "cpu"
  std::string fallback_reason;  // non-empty when "auto" fell back to the CPU: why GL failed
};

// backend: "auto" (GL on a hardware device; else the CPU renderer with fallback_reason set and
// a warning logged, also when the only GL is a software rasterizer such as llvmpipe), "gl" (GL
// on whatever device, llvmpipe included, or kUnavailable with the reason), "cpu".
// kInvalidArgument for any other name.
Result<Backend> CreateRenderer(std::string_view backend,
                               const render::CpuRendererOptions& cpu_options = {},
                               const GlRendererOptions& gl_options = {});

}  // namespace splatcast::render_gl
