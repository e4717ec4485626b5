// Live Link Face UDP v6 packets (§3.1): DecodeLiveLinkFace (the stream
// decoder is a thin wrapper around it).
#include <splatcast/osc/mocap.h>

#include "fuzz_util.h"

using namespace splatcast;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto bytes = std::as_bytes(std::span(data, size));
  auto packet = osc::DecodeLiveLinkFace(bytes);
  if (packet && packet->frame) fuzz::CheckFrame(*packet->frame);
  if (!packet) FUZZ_ASSERT(!packet.error().message.empty());
  return 0;
}
