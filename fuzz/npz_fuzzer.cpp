// NPZ archives (libzip: stored, deflated, zip64) and the NPY arrays inside; a bare NPY when the
// input starts with the NPY magic.
#include <splatcast/formats/array_file.h>
#include <splatcast/formats/npy.h>

#include <cstring>

#include "fuzz_util.h"

using namespace splatcast;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::span<const uint8_t> bytes(data, size);
  if (size >= 6 && std::memcmp(data, "\x93NUMPY", 6) == 0) {
    auto array = formats::ParseNpy(bytes, "fuzz.npy");
    if (array) {
      FUZZ_ASSERT(int64_t(array->bytes.size()) ==
                  array->NumElements() * formats::DTypeSize(array->dtype));
    }
    return 0;
  }
  (void)formats::ParseNpz(bytes, "fuzz.npz");
  return 0;
}
