# End-to-end tests: splatcastd as a real process on loopback, mocap in, H.264 out.
add_library(splatcast_integration_support STATIC server_process.cpp)
target_link_libraries(splatcast_integration_support PUBLIC splatcast::core splatcast_test_support
  PRIVATE splatcast::arkit splatcast::dataset splatcast_build_flags)

splatcast_add_test(NAME server_integration_test
  SOURCES server_integration_test.cpp
  DEPS splatcast_integration_support splatcast::client splatcast::dataset splatcast::arkit
  LABELS integration)
add_dependencies(server_integration_test splatcastd splatcast)

splatcast_add_test(NAME config_docs_test
  SOURCES config_docs_test.cpp
  DEPS splatcast_server
  LABELS unit)

splatcast_add_test(NAME server_lifecycle_test
  SOURCES server_lifecycle_test.cpp
  DEPS splatcast_integration_support splatcast::client splatcast::dataset splatcast::auth
  LABELS integration)
add_dependencies(server_lifecycle_test splatcastd splatcast)

splatcast_add_test(NAME server_avatar_test
  SOURCES server_avatar_test.cpp
  DEPS splatcast_integration_support splatcast::client
  LABELS integration)
add_dependencies(server_avatar_test splatcastd splatcast)

splatcast_add_test(NAME server_udp_flood_test
  SOURCES server_udp_flood_test.cpp
  DEPS splatcast_integration_support splatcast::osc splatcast::arkit
  LABELS integration)
add_dependencies(server_udp_flood_test splatcastd)

splatcast_add_test(NAME server_hostile_test
  SOURCES server_hostile_test.cpp
  DEPS splatcast_integration_support splatcast::client splatcast::dataset splatcast::arkit
  LABELS integration)
add_dependencies(server_hostile_test splatcastd)

# Voice: the test makes and checks real Opus packets (the server itself never decodes them).
pkg_check_modules(OPUS REQUIRED IMPORTED_TARGET opus)
splatcast_add_test(NAME server_voice_test
  SOURCES server_voice_test.cpp
  DEPS splatcast_integration_support splatcast::client PkgConfig::OPUS
  LABELS integration)
add_dependencies(server_voice_test splatcastd)
