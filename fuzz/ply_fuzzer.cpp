// PLY files (ascii and binary, any element layout), then the 3DGS / GaussianAvatars view of them.
#include <splatcast/formats/ply.h>

#include "fuzz_util.h"

using namespace splatcast;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto ply = formats::ParsePly(std::span(data, size), "fuzz.ply");
  if (!ply) return 0;
  auto gaussians = formats::GaussianPlyFromData(*ply);
  if (gaussians) {
    const auto n = size_t(gaussians->count);
    FUZZ_ASSERT(gaussians->xyz.size() == 3 * n);
    FUZZ_ASSERT(gaussians->opacity.size() == n);
    FUZZ_ASSERT(gaussians->rotation.size() == 4 * n);
  }
  return 0;
}
