# splatcast_proto: C++ generated at build time from splatcast/v1/*.proto (never committed).
# The browser client generates its JavaScript from the same files.
set(SPLATCAST_PROTO_FILES
  ${CMAKE_CURRENT_SOURCE_DIR}/splatcast/v1/common.proto
  ${CMAKE_CURRENT_SOURCE_DIR}/splatcast/v1/server.proto
  ${CMAKE_CURRENT_SOURCE_DIR}/splatcast/v1/client.proto)
add_library(splatcast_proto STATIC ${SPLATCAST_PROTO_FILES})
add_library(splatcast::proto ALIAS splatcast_proto)
protobuf_generate(TARGET splatcast_proto LANGUAGE cpp
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
target_include_directories(splatcast_proto SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(splatcast_proto PUBLIC protobuf::libprotobuf)
set_target_properties(splatcast_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)
# Debian's libprotobuf is built without TSan, and map_field.h adds members to MapFieldBase under
# __SANITIZE_THREAD__: code that includes the headers must see the library's layout, or every
# protobuf map access crashes in a TSan build.
if(SPLATCAST_SANITIZE MATCHES "thread" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(splatcast_proto PUBLIC -U__SANITIZE_THREAD__)
endif()
