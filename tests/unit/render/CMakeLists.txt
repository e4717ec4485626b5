# alloc_test.cpp replaces the global operator new to count allocations; under a sanitizer that
# would take the heap checks away from the whole binary, so it is left out there.
set(render_test_sources render_test.cpp reference_renderer.cpp)
if(NOT SPLATCAST_SANITIZE)
  list(APPEND render_test_sources alloc_test.cpp)
endif()
splatcast_add_test(NAME render_test
  SOURCES ${render_test_sources}
  DEPS splatcast::render splatcast::scene)
# The demo avatar (procedural head + synth avatar) through FLAME, binding and both renderers.
splatcast_add_test(NAME render_avatar_test
  SOURCES demo_avatar_test.cpp reference_renderer.cpp
  DEPS splatcast::render splatcast::avatar splatcast::synth splatcast::flame)
splatcast_add_test(NAME render_sequence_test
  SOURCES sequence_metrics_test.cpp
  DEPS splatcast::render splatcast::image splatcast::scene)
# `splatcast eval --avatar / --drive` through the CLI (ISI / ITF in the tables).
splatcast_add_test(NAME render_eval_cli_test
  SOURCES eval_cli_test.cpp
  DEPS splatcast::core
  LABELS integration)
add_dependencies(render_eval_cli_test splatcast)
