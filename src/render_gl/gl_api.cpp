#include "gl_api.h"

namespace splatcast::render_gl {

Status GlApi::Load(ProcLoader loader, const std::string& source) {
#define SPLATCAST_GL_LOAD(type, name)                                                   \
  name = reinterpret_cast<type>(loader("gl" #name));                                    \
  if (!name)                                                                            \
    return Unexpected(ErrorCode::kUnavailable,                                          \
                      "render_gl: " + source + " has no OpenGL entry point gl" #name);
  SPLATCAST_GL_FUNCTIONS(SPLATCAST_GL_LOAD)
#undef SPLATCAST_GL_LOAD
  return Ok();
}

}  // namespace splatcast::render_gl
