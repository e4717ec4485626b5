// OSC packets (messages and nested bundles) from untrusted UDP bytes: osc::DecodePacket.
#include <splatcast/osc/message.h>

#include "fuzz_util.h"

using namespace splatcast;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto bytes = std::as_bytes(std::span(data, size));
  (void)osc::LooksLikeOsc(bytes);
  osc::DecodeLimits limits;
  auto packet = osc::DecodePacket(bytes, limits);
  if (packet) {
    FUZZ_ASSERT(packet->messages.size() <= limits.max_messages);
    for (const auto& m : packet->messages) {
      FUZZ_ASSERT(!m.address.empty() && m.address[0] == '/');
      FUZZ_ASSERT(m.types.size() == m.args.size());
      for (size_t i = 0; i < m.args.size(); ++i) {
        (void)m.Number(i);
        (void)m.String(i);
      }
    }
    if (!packet->is_bundle) FUZZ_ASSERT(packet->messages.size() == 1);
  } else {
    FUZZ_ASSERT(!packet.error().message.empty());
  }
  auto message = osc::DecodeMessage(bytes);
  if (message) FUZZ_ASSERT(message->types.size() == message->args.size());
  return 0;
}
