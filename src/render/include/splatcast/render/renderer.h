// The renderer interface: world-space Gaussians + a camera -> an image, following the reference
// 3DGS rasterizer (graphdeco-inria/diff-gaussian-rasterization) exactly. Backend-neutral: the CPU
// tile rasterizer is one implementation; a GL compute backend can sit behind the same interface.
#pragma once

#include <cstdint>
#include <memory>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include <splatcast/core/image.h>
#include <splatcast/core/result.h>
#include <splatcast/scene/camera.h>
#include <splatcast/scene/gaussian_cloud.h>
#include <splatcast/scene/thread_pool.h>

namespace splatcast::render {

inline constexpr int kTileSize = 16;
// Larger requests fail with kInvalidArgument instead of allocating gigabytes.
inline constexpr int kMaxImageDimension = 8192;
inline constexpr int64_t kMaxImagePixels = int64_t(4096) * 4096;

struct RenderOptions {
  Eigen::Vector3f background = Eigen::Vector3f::Ones();  // GaussianAvatars viewer: white
  float scale_modifier = 1.0f;                             // multiplies every scale
};

// Timings of the last frame (milliseconds) and work counters.
struct RenderStats {
  double preprocess_ms = 0;  // cull, project, covariance, SH colour
  double sort_ms = 0;        // depth sort + per-tile lists
  double blend_ms = 0;       // per-pixel front-to-back compositing + output write
  double total_ms = 0;
  int64_t gaussians = 0;     // input count
  int64_t dropped_non_finite = 0;
  int64_t visible = 0;       // survived culling and touch at least one tile
  int64_t pairs = 0;         // (tile, Gaussian) pairs
  int64_t evaluations = 0;   // Gaussian-pixel evaluations (SIMD lanes included)
};

// Linear float output, no clamping (as the reference): colour = C + T * background.
struct FrameBuffer {
  int width = 0;
  int height = 0;
  std::vector<float> color;          // height * width * 3, interleaved RGB, top row first
  std::vector<float> transmittance;  // height * width, the final T of each pixel
  void Resize(int w, int h) {
    width = w;
    height = h;
    color.resize(size_t(w) * h * 3);
    transmittance.resize(size_t(w) * h);
  }
};

// Where a frame goes; set one or both. `image` must have channels 3 (RGB8) or 4 (RGBA8, alpha =
// 1 - T); it is resized to the camera size. 8-bit values are floor(255 * clamp(x, 0, 1) + 0.5).
struct RenderTarget {
  FrameBuffer* frame = nullptr;
  core::Image* image = nullptr;
};

class Renderer {
 public:
  virtual ~Renderer() = default;
  virtual std::string_view Name() const = 0;
  // Renders one frame. Gaussians with NaN/Inf attributes are skipped (counted in the stats).
  // Fails on an invalid camera, inconsistent cloud, an oversized image or an empty target.
  virtual Status Render(const scene::GaussianCloud& cloud, const scene::Camera& camera,
                        const RenderOptions& options, const RenderTarget& target) = 0;
  virtual const RenderStats& LastStats() const = 0;
};

// SIMD paths of the CPU renderer; a path the machine lacks falls back to the next one down.
enum class CpuSimd { kBest, kAvx512, kAvx2, kScalar };

struct CpuRendererOptions {
  scene::ThreadPool* pool = nullptr;  // borrowed; when null the renderer owns a pool of `threads`
  int threads = 0;                    // 0 = all hardware threads
  bool allow_simd = true;             // false forces the portable scalar loops
  CpuSimd simd = CpuSimd::kBest;      // the most capable path to use
  // Skip the (Gaussian, pixel) pairs outside the ellipse where alpha can reach 1/255, at tile,
  // row and span level. Exact: the image is identical with it off (the reference's full tile
  // rectangles, much slower), which the tests check.
  bool alpha_cull = true;
};
std::unique_ptr<Renderer> CreateCpuRenderer(const CpuRendererOptions& options = {});

// Backends by name ("cpu"); kUnavailable for names that are not built.
Result<std::unique_ptr<Renderer>> CreateRenderer(std::string_view backend,
                                                 const CpuRendererOptions& cpu_options = {});

// kInvalidArgument naming the size when it is not positive or above the limits.
Status ValidateImageSize(int width, int height);
// Float frame -> 8-bit RGB/RGBA with the rounding of RenderTarget::image.
void ToImage(const FrameBuffer& frame, int channels, core::Image* image);
// Which SIMD path the CPU blend uses on this machine by default ("avx512", "avx2" or "scalar").
std::string_view CpuSimdPath();

}  // namespace splatcast::render
