#include <splatcast/render/sequence_metrics.h>

#include <string>

#include <splatcast/image/metrics.h>

namespace splatcast::render {

Result<SequenceStability> RenderStability(Renderer& renderer, const scene::Camera& camera,
                                          const RenderOptions& options, int frames,
                                          const FramePoser& pose) {
  if (frames < 2)
    return Unexpected(ErrorCode::kInvalidArgument,
                      "render stability: needs at least 2 frames, got " + std::to_string(frames));
  if (camera.width < image::kSsimWindow || camera.height < image::kSsimWindow)
    return Unexpected(ErrorCode::kInvalidArgument,
                      "render stability: image " + std::to_string(camera.width) + "x" +
                          std::to_string(camera.height) + " is smaller than the SSIM window");
  image::TemporalStability stability;
  core::Image frame(camera.width, camera.height, 3);
  SequenceStability out;
  for (int t = 0; t < frames; ++t) {
    auto cloud = pose(t);
    if (!cloud)
      return Unexpected(cloud.error().code,
                        "render stability: frame " + std::to_string(t) + ": " + cloud.error().message);
    SPLATCAST_RETURN_IF_ERROR(renderer.Render(**cloud, camera, options, {.image = &frame}));
    out.render_ms += renderer.LastStats().total_ms;
    SPLATCAST_RETURN_IF_ERROR(stability.Add(frame));
  }
  out.frames = frames;
  out.isi = stability.Isi();
  out.itf = stability.Itf();
  out.identical_pairs = stability.identical_pairs();
  out.render_ms /= frames;
  return out;
}

}  // namespace splatcast::render
