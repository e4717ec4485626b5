option(SPLATCAST_BUILD_TESTS "Build the GoogleTest suites" ON)
option(SPLATCAST_BUILD_BENCH "Build the Google Benchmark binaries" ON)
option(SPLATCAST_WERROR "Treat warnings as errors (ON in CI)" OFF)
option(SPLATCAST_FUZZ "Build the libFuzzer targets in fuzz/ (clang only; see scripts/fuzz.sh)" OFF)
set(SPLATCAST_SANITIZE "" CACHE STRING "Sanitizers to enable, e.g. address,undefined or thread")

# Reuse object files across build folders when ccache is installed (never required).
find_program(SPLATCAST_CCACHE ccache)
if(SPLATCAST_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_C_COMPILER_LAUNCHER ${SPLATCAST_CCACHE})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${SPLATCAST_CCACHE})
endif()
