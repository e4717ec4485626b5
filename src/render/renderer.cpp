#include <splatcast/render/renderer.h>

#include <string>

#include "cpu_internal.h"

namespace splatcast::render {

Status ValidateImageSize(int width, int height) {
  const std::string size = std::to_string(width) + "x" + std::to_string(height);
  if (width <= 0 || height <= 0)
    return Unexpected(ErrorCode::kInvalidArgument, "render: image size must be positive, got " + size);
  if (width > kMaxImageDimension || height > kMaxImageDimension ||
      int64_t(width) * height > kMaxImagePixels)
    return Unexpected(ErrorCode::kInvalidArgument,
                      "render: image " + size + " exceeds the limit of " +
                          std::to_string(kMaxImageDimension) + " per side and " +
                          std::to_string(kMaxImagePixels) + " pixels");
  return Ok();
}

void ToImage(const FrameBuffer& frame, int channels, core::Image* image) {
  image->Resize(frame.width, frame.height, channels);
  const size_t n = size_t(frame.width) * size_t(frame.height);
  auto to8 = [](float x) {
    x = x < 0.0f ? 0.0f : (x > 1.0f ? 1.0f : x);
    return uint8_t(x * 255.0f + 0.5f);
  };
  for (size_t p = 0; p < n; ++p) {
    uint8_t* out = &image->pixels[p * size_t(channels)];
    for (int c = 0; c < 3; ++c) out[c] = to8(frame.color[p * 3 + size_t(c)]);
    if (channels == 4) out[3] = to8(1.0f - frame.transmittance[p]);
  }
}

std::string_view CpuSimdPath() {
  return cpu::HasAvx512() ? "avx512" : cpu::HasAvx2() ? "avx2" : "scalar";
}

Result<std::unique_ptr<Renderer>> CreateRenderer(std::string_view backend,
                                                 const CpuRendererOptions& cpu_options) {
  if (backend == "cpu" || backend == "auto") return CreateCpuRenderer(cpu_options);
  return Unexpected(ErrorCode::kUnavailable,
                    "render: backend '" + std::string(backend) + "' is not built (available: cpu)");
}

}  // namespace splatcast::render
