# GL renderer vs the CPU renderer (the oracle) under whatever GL the machine has (llvmpipe in CI).
splatcast_add_test(NAME render_gl_test
  SOURCES gl_render_test.cpp gl_avatar_test.cpp
  DEPS splatcast::render_gl splatcast::render splatcast::avatar splatcast::synth splatcast::flame
  LABELS unit)

# Every shader variant, the subgroup ones included, through glslangValidator (skipped without
# Debian's glslang-tools).
add_test(NAME render_gl_shaders_glslang
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_shaders.sh ${PROJECT_SOURCE_DIR}/src/render_gl/shaders)
set_tests_properties(render_gl_shaders_glslang PROPERTIES LABELS unit SKIP_RETURN_CODE 77 TIMEOUT 60)
