# Headless OpenGL 4.5 compute renderer (EGL device / surfaceless, OSMesa fallback) and the
# backend selection (auto | gl | cpu). GL entry points are loaded at run time; libOSMesa is
# dlopen'ed, so only libEGL is linked.
find_package(OpenGL REQUIRED COMPONENTS EGL)

set(SPLATCAST_GL_SHADERS
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/common.glsl
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/group_scan.glsl
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/bind_faces.comp
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/bind_gaussians.comp
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/preprocess.comp
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/scan.comp
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/radix.comp
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/ranges.comp
  ${CMAKE_CURRENT_SOURCE_DIR}/shaders/raster.comp)
set(SPLATCAST_GL_SHADER_HEADER ${CMAKE_CURRENT_BINARY_DIR}/generated/splatcast_gl_shaders.h)
add_custom_command(
  OUTPUT ${SPLATCAST_GL_SHADER_HEADER}
  COMMAND ${CMAKE_COMMAND} -DOUT=${SPLATCAST_GL_SHADER_HEADER} "-DINPUTS=${SPLATCAST_GL_SHADERS}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_shaders.cmake
  DEPENDS ${SPLATCAST_GL_SHADERS} ${CMAKE_CURRENT_SOURCE_DIR}/embed_shaders.cmake
  COMMENT "Embedding GL compute shaders"
  VERBATIM)

splatcast_add_module(NAME render_gl
  SOURCES gl_api.cpp gl_context.cpp gl_renderer.cpp backend.cpp ${SPLATCAST_GL_SHADER_HEADER}
  PUBLIC_DEPS splatcast::render splatcast::avatar splatcast::scene splatcast::core
  PRIVATE_DEPS OpenGL::EGL ${CMAKE_DL_LIBS})
target_include_directories(splatcast_render_gl PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)

