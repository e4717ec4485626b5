// Python pickles (protocols 0-4, numpy arrays, chumpy, scipy sparse) without Python.
#include <splatcast/formats/pkl.h>

#include "fuzz_util.h"

using namespace splatcast;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)formats::ParsePickle(std::span(data, size), "fuzz.pkl");
  return 0;
}
