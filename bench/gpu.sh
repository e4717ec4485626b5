#!/usr/bin/env bash
# Builds and runs the GL renderer benchmark on an NVIDIA machine through the EGL device platform
# (no display, no X): bench/gpu.sh [BUILD_DIR]   (default build-gpu)
#
# Needs the NVIDIA driver's EGL (libEGL_nvidia.so.0 with a GLVND vendor file, as the container
# toolkit injects with NVIDIA_DRIVER_CAPABILITIES=graphics) and splatcast's build dependencies
# (scripts/install-deps.sh). Prints the device, then the render_gl_bench table: fps and GPU
# stage times for the demo avatar (100k Gaussians) at 256^2 and 512^2, CPU rows for comparison,
# then the GL rows once more with 16x16 blend tiles. Extra arguments go to the benchmark.
# SPLATCAST_GPU_ALLOW_SOFTWARE=1 lets it run on Mesa's llvmpipe (to try the script anywhere).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD_DIR="${1:-$ROOT/build-gpu}"
JOBS="$(nproc 2>/dev/null || echo 4)"

if command -v nvidia-smi >/dev/null 2>&1; then
  nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader || true
elif [ "${SPLATCAST_GPU_ALLOW_SOFTWARE:-0}" != "1" ]; then
  echo "gpu.sh: nvidia-smi not found: no NVIDIA driver on this machine" >&2
  exit 2
fi
vendor_ok=0
for f in /usr/share/glvnd/egl_vendor.d/*nvidia*.json /etc/glvnd/egl_vendor.d/*nvidia*.json; do
  [ -e "$f" ] && vendor_ok=1
done
if [ "$vendor_ok" = 0 ] && [ "${SPLATCAST_GPU_ALLOW_SOFTWARE:-0}" != "1" ]; then
  echo "gpu.sh: no GLVND EGL vendor file for NVIDIA (10_nvidia.json); in a container set" \
       "NVIDIA_DRIVER_CAPABILITIES=graphics,compute,utility,video (see Dockerfile VARIANT=nvidia)" >&2
  exit 2
fi

if ! command -v cmake >/dev/null 2>&1 || ! pkg-config --exists egl 2>/dev/null; then
  bash "$ROOT/scripts/install-deps.sh"
fi
cmake -S "$ROOT" -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release -DSPLATCAST_BUILD_TESTS=OFF \
  -DSPLATCAST_BUILD_BENCH=ON >/dev/null
cmake --build "$BUILD_DIR" --target render_gl_bench -j"$JOBS"

# The EGL device platform on the NVIDIA device (hardware devices are tried first).
export SPLATCAST_GL_PLATFORM="${SPLATCAST_GL_PLATFORM:-egl-device}"
export __GLX_VENDOR_LIBRARY_NAME=nvidia
"$BUILD_DIR/bench/render_gl/render_gl_bench" --benchmark_counters_tabular=true \
  --benchmark_min_time="${SPLATCAST_GPU_MIN_TIME:-3}" "${@:2}" | tee "$BUILD_DIR/render_gl_bench.txt"
# The GL rows again with 16x16 blend tiles (the default is 8x8): which suits this GPU better.
echo "=== GL rows with SPLATCAST_GL_BLEND_TILE=16 ==="
SPLATCAST_GL_BLEND_TILE=16 "$BUILD_DIR/bench/render_gl/render_gl_bench" --benchmark_counters_tabular=true \
  --benchmark_min_time="${SPLATCAST_GPU_MIN_TIME:-3}" --benchmark_filter='backend:[12]' \
  | tee -a "$BUILD_DIR/render_gl_bench.txt"
if [ "${SPLATCAST_GPU_ALLOW_SOFTWARE:-0}" != "1" ] && grep -q "llvmpipe" "$BUILD_DIR/render_gl_bench.txt"; then
  echo "gpu.sh: the GL context is Mesa llvmpipe, not the NVIDIA GPU (EGL device not found)" >&2
  exit 3
fi
