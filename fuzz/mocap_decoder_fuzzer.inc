// Body shared by the stateful decoder targets: feed a run of datagrams with a moving clock,
// polling between them like the ingest thread does, and check every committed frame.
// Defines LLVMFuzzerTestOneInput for SPLATCAST_FUZZ_PROTOCOL.
#include <splatcast/osc/mocap.h>

#include "fuzz_util.h"

using namespace splatcast;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto decoder = osc::CreateDecoder(SPLATCAST_FUZZ_PROTOCOL);
  std::vector<arkit::BlendshapeFrame> frames;
  int64_t now_us = 1'000'000;
  uint64_t last_sequence = 0;
  auto check = [&](const arkit::BlendshapeFrame& f) {
    fuzz::CheckFrame(f);
    FUZZ_ASSERT(f.sequence > last_sequence);
    last_sequence = f.sequence;
  };
  for (const auto& d : fuzz::SplitDatagrams(data, size)) {
    now_us += d.step_us;
    if (auto f = decoder->Poll(now_us)) check(*f);
    frames.clear();
    auto before = decoder->counters().rejected;
    auto status = decoder->Feed(d.bytes, now_us, frames);
    if (!status) {
      FUZZ_ASSERT(frames.empty());
      FUZZ_ASSERT(decoder->counters().rejected > before);
    }
    for (const auto& f : frames) check(f);
  }
  if (auto f = decoder->Poll(now_us + 10'000'000)) check(*f);
  FUZZ_ASSERT(!decoder->HasPending());
  return 0;
}
