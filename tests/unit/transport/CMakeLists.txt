splatcast_add_test(NAME transport_test SOURCES transport_test.cpp DEPS splatcast::transport splatcast::core)
# The path and file checks are private to src/transport; the test reaches them directly.
target_include_directories(transport_test PRIVATE ${PROJECT_SOURCE_DIR}/src/transport)
