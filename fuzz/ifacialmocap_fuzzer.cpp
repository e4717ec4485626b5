// iFacialMocap text datagrams (§4.2): "name-value|...|=head#...|rightEye#...|leftEye#...|".
#include <splatcast/osc/mocap.h>

#include <string_view>

#include "fuzz_util.h"

using namespace splatcast;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string_view text(reinterpret_cast<const char*>(data), size);
  int unknown = 0;
  auto frame = osc::DecodeIFacialMocap(text, &unknown);
  if (frame) fuzz::CheckFrame(*frame);
  FUZZ_ASSERT(unknown >= 0);
  static auto decoder = osc::CreateDecoder(osc::Protocol::kIFacialMocap);
  std::vector<arkit::BlendshapeFrame> frames;
  (void)decoder->Feed(std::as_bytes(std::span(data, size)), 1'000'000, frames);
  for (const auto& f : frames) fuzz::CheckFrame(f);
  return 0;
}
