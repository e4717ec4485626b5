splatcast_add_module(NAME render
  SOURCES renderer.cpp cpu_renderer.cpp preprocess.cpp blend.cpp sequence_metrics.cpp
  PUBLIC_DEPS splatcast::scene splatcast::core
  PRIVATE_DEPS splatcast::image)
