splatcast_add_module(NAME core
  SOURCES result.cpp check.cpp log.cpp progress.cpp file.cpp text.cpp token_bucket.cpp
  PUBLIC_DEPS spdlog::spdlog Threads::Threads)
