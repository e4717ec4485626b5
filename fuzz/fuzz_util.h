// Shared helpers for the libFuzzer targets: invariant checks that abort (so a broken promise of
// a parser is a crash the fuzzer reports) and the length-prefixed datagram framing used by the
// stateful mocap decoders.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <span>
#include <vector>

#include <splatcast/arkit/blendshapes.h>

namespace splatcast::fuzz {

// Aborts with a message: libFuzzer records the input as a crash.
#define FUZZ_ASSERT(cond)                                                         \
  do {                                                                            \
    if (!(cond)) {                                                                \
      std::fprintf(stderr, "fuzz invariant failed: %s (%s:%d)\n", #cond, __FILE__, \
                   __LINE__);                                                     \
      std::abort();                                                               \
    }                                                                             \
  } while (0)

// A fuzz input for a stateful decoder is a run of datagrams, each preceded by a two-byte
// big-endian length and a one-byte clock step (milliseconds until it "arrives"). A length past
// the end takes what is left, so every input means something.
struct TimedDatagram {
  std::span<const std::byte> bytes;
  int64_t step_us = 0;
};

inline std::vector<TimedDatagram> SplitDatagrams(const uint8_t* data, size_t size) {
  std::vector<TimedDatagram> out;
  size_t pos = 0;
  while (pos + 3 <= size && out.size() < 256) {
    size_t len = (size_t(data[pos]) << 8) | data[pos + 1];
    int64_t step_us = int64_t(data[pos + 2]) * 1000;
    pos += 3;
    len = std::min(len, size - pos);
    out.push_back({std::as_bytes(std::span(data + pos, len)), step_us});
    pos += len;
  }
  return out;
}

// What every decoded frame promises (osc/mocap.h): weights clamped to [0, 1], finite pose.
inline void CheckFrame(const arkit::BlendshapeFrame& f) {
  for (float w : f.weights) FUZZ_ASSERT(w >= 0.0f && w <= 1.0f);
  for (float v : f.head_rotation) FUZZ_ASSERT(std::isfinite(v));
  for (float v : f.head_translation) FUZZ_ASSERT(std::isfinite(v));
  for (float v : f.left_eye) FUZZ_ASSERT(std::isfinite(v));
  for (float v : f.right_eye) FUZZ_ASSERT(std::isfinite(v));
}

}  // namespace splatcast::fuzz
