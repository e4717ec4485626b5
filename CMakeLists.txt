# splatcast: live 3D Gaussian head avatars driven by phone mocap, streamed to browsers.
# This file is the table of contents: options, dependencies, then modules in layer order.
cmake_minimum_required(VERSION 3.25)
project(splatcast VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

include(cmake/SplatcastOptions.cmake)
include(cmake/SplatcastDependencies.cmake)
include(cmake/SplatcastCompileOptions.cmake)
include(cmake/SplatcastModule.cmake)

if(SPLATCAST_BUILD_TESTS)
  enable_testing()
endif()

# Modules in layer order; see docs/architecture.md for what each may depend on.
set(SPLATCAST_MODULE_DIRS
  src/core          # Result/Error, CHECK, logging, progress, Image, files
  src/auth          # signed, expiring room join tokens (HMAC-SHA256)
  src/lifecycle     # pod capacity (readiness, autoscaling metric) and bounded draining
  src/rooms         # sessions, joins, roles, rate limits, coalesced room state (no I/O)
  src/arkit         # ARKit blendshape vocabulary, BlendshapeFrame, name orders
  src/formats       # NPY/NPZ, PLY, OBJ, pickle
  src/flame         # FLAME 2023 model, teeth, forward pass
  src/synth         # procedural FLAME-format head and demo Gaussian avatar
  src/mapper        # ARKit -> FLAME regressors, W_ER prior fitting, metrics, per-frame mapping
  src/dataset       # mocap sequences (CSV), paired datasets, synthetic benchmark (uses mapper's fitter)
  src/scene         # camera, Gaussian cloud (SoA)
  src/image         # PNG, SSIM/PSNR
  src/avatar        # GaussianAvatars avatar: Gaussians bound to FLAME triangles
  src/render        # renderer interface, CPU tile rasterizer
  src/render_gl     # OpenGL compute renderer (EGL / OSMesa), backend selection auto/gl/cpu
  src/video         # offline mp4 writing for `splatcast render`
  src/osc           # OSC and mocap protocol decoders (liblo)
  src/ingest        # Asio UDP receivers -> latest BlendshapeFrame per source
  src/encode        # H.264 / MJPEG encoders (libavcodec)
  src/transport     # libwebsockets server
  src/pipeline      # per-avatar animate/render/encode stages
  src/client        # headless viewer: WebSocket client, H.264 decode, latency
)
foreach(dir IN LISTS SPLATCAST_MODULE_DIRS)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/proto/CMakeLists.txt)
  add_subdirectory(proto)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/server/CMakeLists.txt)
  add_subdirectory(server)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/client_web/CMakeLists.txt)
  add_subdirectory(client_web)  # the browser client: npm build into client_web/dist, web/e2e tests
endif()

# Layer 4: executables.
add_subdirectory(tools)

if(SPLATCAST_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(SPLATCAST_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(SPLATCAST_FUZZ)
  add_subdirectory(fuzz)  # libFuzzer targets (clang), scripts/fuzz.sh
endif()
