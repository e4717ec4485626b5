splatcast_add_test(NAME render_test
  SOURCES render_test.cpp reference_renderer.cpp alloc_test.cpp
  DEPS splatcast::render splatcast::scene)
# The demo avatar (procedural head + synth avatar) through FLAME, binding and both renderers.
splatcast_add_test(NAME render_avatar_test
  SOURCES demo_avatar_test.cpp reference_renderer.cpp
  DEPS splatcast::render splatcast::avatar splatcast::synth splatcast::flame)
splatcast_add_test(NAME render_sequence_test
  SOURCES sequence_metrics_test.cpp
  DEPS splatcast::render splatcast::image splatcast::scene)
