// Mocap sequences: the recording CSV (what splatcastd writes and replays) directly, and through
// ParseSequence's format detection (also Live Link Face CSV and Face Cap .txt).
#include <splatcast/dataset/sequence.h>

#include <string_view>

#include "fuzz_util.h"

using namespace splatcast;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string_view text(reinterpret_cast<const char*>(data), size);
  auto frames = dataset::ParseRecordingCsv(text, "fuzz.csv");
  if (frames) {
    for (const auto& f : *frames) {
      for (float w : f.weights) FUZZ_ASSERT(std::isfinite(w));
    }
  }
  (void)dataset::ParseSequence(text, "fuzz.csv");
  return 0;
}
