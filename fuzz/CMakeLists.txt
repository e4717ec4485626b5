# libFuzzer targets, one per parser of untrusted bytes (docs/reliability.md). Built only with
# -DSPLATCAST_FUZZ=ON and clang; scripts/fuzz.sh (make fuzz) configures build-fuzz with
# -DSPLATCAST_SANITIZE=address,undefined,fuzzer-no-link so every library is instrumented too.
# Seed corpora: fuzz/corpus/<target>/ (small, committed); the growing corpus stays in the build.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "SPLATCAST_FUZZ needs clang (CXX=clang++-14), not ${CMAKE_CXX_COMPILER_ID}")
endif()

function(splatcast_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} splatcast::arkit splatcast_build_flags)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set_property(GLOBAL APPEND PROPERTY SPLATCAST_FUZZERS ${name})
endfunction()

splatcast_add_fuzzer(osc_packet_fuzzer DEPS splatcast::osc)
splatcast_add_fuzzer(facecap_fuzzer DEPS splatcast::osc)
splatcast_add_fuzzer(vmc_fuzzer DEPS splatcast::osc)
splatcast_add_fuzzer(livelink_fuzzer DEPS splatcast::osc)
splatcast_add_fuzzer(ifacialmocap_fuzzer DEPS splatcast::osc)
splatcast_add_fuzzer(client_message_fuzzer DEPS splatcast_server splatcast::transport)
splatcast_add_fuzzer(config_fuzzer DEPS splatcast_server)
splatcast_add_fuzzer(ply_fuzzer DEPS splatcast::formats)
splatcast_add_fuzzer(npz_fuzzer DEPS splatcast::formats)
splatcast_add_fuzzer(pkl_fuzzer DEPS splatcast::formats)
splatcast_add_fuzzer(obj_fuzzer DEPS splatcast::formats)
splatcast_add_fuzzer(recording_csv_fuzzer DEPS splatcast::dataset)

get_property(fuzzers GLOBAL PROPERTY SPLATCAST_FUZZERS)
add_custom_target(fuzzers DEPENDS ${fuzzers})
