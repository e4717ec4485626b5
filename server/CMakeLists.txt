# splatcastd: the daemon. The library holds everything but main(), so tests can use the config.
add_library(splatcast_server STATIC config.cpp daemon.cpp demo.cpp frame_sources.cpp metrics.cpp phone_setup.cpp protocol.cpp
  mocap_status.cpp recordings.cpp replayer.cpp secrets.cpp)
target_include_directories(splatcast_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(splatcast_server
  PUBLIC splatcast::core
  PRIVATE splatcast::auth splatcast::rooms splatcast::lifecycle splatcast::transport splatcast::pipeline splatcast::encode splatcast::ingest splatcast::osc
          splatcast::dataset splatcast::arkit splatcast::avatar splatcast::flame splatcast::mapper
          splatcast::render splatcast::render_gl splatcast::scene splatcast::synth splatcast_proto yaml-cpp splatcast_build_flags)

add_executable(splatcastd main.cpp)
target_link_libraries(splatcastd PRIVATE splatcast_server CLI11::CLI11 splatcast_build_flags)
