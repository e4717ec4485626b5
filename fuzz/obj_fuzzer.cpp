// Wavefront OBJ meshes: every face index must land inside the vertex (and texcoord) arrays.
#include <splatcast/formats/obj.h>

#include <string_view>

#include "fuzz_util.h"

using namespace splatcast;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto mesh = formats::ParseObj(std::string_view(reinterpret_cast<const char*>(data), size),
                                "fuzz.obj");
  if (!mesh) return 0;
  FUZZ_ASSERT(mesh->vertices.size() % 3 == 0 && mesh->faces.size() % 3 == 0);
  for (int32_t f : mesh->faces) FUZZ_ASSERT(f >= 0 && f < mesh->NumVertices());
  if (!mesh->face_texcoords.empty()) {
    FUZZ_ASSERT(mesh->face_texcoords.size() == mesh->faces.size());
    for (int32_t t : mesh->face_texcoords) {
      FUZZ_ASSERT(t >= 0 && size_t(t) < mesh->texcoords.size() / 2);
    }
  }
  return 0;
}
