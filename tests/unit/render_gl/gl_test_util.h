// Shared by the GL tests: one GL renderer per test process (shader compilation on llvmpipe takes
// a while), skipping only when no OpenGL 4.5 context can be created at all.
#pragma once

#include <gtest/gtest.h>

#include <memory>

#include <splatcast/render_gl/gl_renderer.h>

namespace splatcast::render_gl::test {

inline GlRenderer* SharedRenderer() {
  static std::unique_ptr<GlRenderer> renderer;
  static std::string error;
  static bool tried = false;
  if (!tried) {
    tried = true;
    auto r = GlRenderer::Create();
    if (r) {
      renderer = std::move(*r);
      std::printf("GL renderer: %s\n", renderer->description().c_str());
    } else {
      error = r.error().ToString();
    }
  }
  if (!renderer) std::printf("no GL context: %s\n", error.c_str());
  return renderer.get();
}

#define SPLATCAST_REQUIRE_GL(var)                                                  \
  GlRenderer* var = ::splatcast::render_gl::test::SharedRenderer();                \
  if (!var) GTEST_SKIP() << "no OpenGL 4.5 context can be created on this machine"

}  // namespace splatcast::render_gl::test
