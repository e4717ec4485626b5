// Temporal stability of a rendered animation: ISI (mean SSIM) and ITF (mean PSNR) over adjacent
// frames (image::TemporalStability), rendered one frame at a time, so memory stays at one frame.
// `splatcast eval --avatar` uses it to score each mapping method on the images it produces.
#pragma once

#include <functional>

#include <splatcast/core/result.h>
#include <splatcast/render/renderer.h>
#include <splatcast/scene/camera.h>
#include <splatcast/scene/gaussian_cloud.h>

namespace splatcast::render {

struct SequenceStability {
  int frames = 0;         // frames rendered (pairs = frames - 1)
  double isi = 0;         // mean SSIM(frame_t, frame_t+1), 1 = identical frames
  double itf = 0;         // mean PSNR(frame_t, frame_t+1) in dB over the pairs that differ
  int identical_pairs = 0;  // pairs with identical frames (excluded from itf)
  double render_ms = 0;   // mean renderer time per frame
};

// Poses the scene for frame t; the returned cloud must stay valid until the next call.
using FramePoser = std::function<Result<const scene::GaussianCloud*>(int t)>;

// Renders frames [0, frames) as RGB8 (the 8-bit images the metrics are defined on) and scores
// them. kInvalidArgument when frames < 2 or the camera is smaller than the 11-pixel SSIM window;
// errors of the poser or the renderer are passed on with the frame number.
Result<SequenceStability> RenderStability(Renderer& renderer, const scene::Camera& camera,
                                          const RenderOptions& options, int frames,
                                          const FramePoser& pose);

}  // namespace splatcast::render
