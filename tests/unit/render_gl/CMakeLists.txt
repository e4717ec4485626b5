# GL renderer vs the CPU renderer (the oracle) under whatever GL the machine has (llvmpipe in CI).
splatcast_add_test(NAME render_gl_test
  SOURCES gl_render_test.cpp gl_avatar_test.cpp
  DEPS splatcast::render_gl splatcast::render splatcast::avatar splatcast::synth splatcast::flame
  LABELS unit)
