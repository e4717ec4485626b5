# splatcast_add_module(NAME <m> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
#   Static library splatcast_<m> with alias splatcast::<m>. Public headers live in
#   src/<m>/include/splatcast/<m>/; everything else stays private.
function(splatcast_add_module)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  set(target splatcast_${ARG_NAME})
  add_library(${target} STATIC ${ARG_SOURCES})
  add_library(splatcast::${ARG_NAME} ALIAS ${target})
  target_include_directories(${target}
    PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${target} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS}
    splatcast_build_flags)
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  set_property(GLOBAL APPEND PROPERTY SPLATCAST_MODULES ${ARG_NAME})
endfunction()

# splatcast_add_test(NAME <t> SOURCES ... DEPS ... [LABELS ...])
#   One GoogleTest executable, registered with ctest test by test.
function(splatcast_add_test)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_DEPS} splatcast_test_support GTest::gtest
    GTest::gmock GTest::gtest_main splatcast_build_flags)
  if(NOT ARG_LABELS)
    set(ARG_LABELS unit)
  endif()
  gtest_discover_tests(${ARG_NAME}
    WORKING_DIRECTORY ${CMAKE_BINARY_DIR}
    DISCOVERY_TIMEOUT 60)
  # Labels are set after discovery: gtest_discover_tests' PROPERTIES flattens a list value, so
  # "integration;slow" would keep only the first label (CMake 3.25).
  set(labels_script "${CMAKE_CURRENT_BINARY_DIR}/${ARG_NAME}_labels.cmake")
  file(WRITE "${labels_script}" "foreach(name IN LISTS ${ARG_NAME}_TESTS)\n"
    "  set_tests_properties(\"\${name}\" PROPERTIES LABELS \"${ARG_LABELS}\")\nendforeach()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${labels_script}")
endfunction()

# splatcast_add_bench(NAME <b> SOURCES ... DEPS ...)
function(splatcast_add_bench)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;DEPS" ${ARGN})
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_DEPS} benchmark::benchmark splatcast_build_flags)
  set_property(GLOBAL APPEND PROPERTY SPLATCAST_BENCHES ${ARG_NAME})
endfunction()
