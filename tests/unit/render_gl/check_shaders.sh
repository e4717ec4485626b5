#!/usr/bin/env bash
# Compiles every GL program variant of src/render_gl (the way gl_renderer.cpp assembles them:
# #version 450, [subgroup extensions], TILE, BTILE (8 and 16), defines, common.glsl, parts) with
# glslangValidator,
# including the subgroup variants that llvmpipe cannot run. Exit 77 (skip) without glslang.
# Usage: check_shaders.sh SHADER_DIR
set -euo pipefail
S="$1"
command -v glslangValidator >/dev/null 2>&1 || { echo "glslangValidator not installed (glslang-tools)"; exit 77; }
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
status=0
build() {  # name subgroups defines parts...
  local name=$1 sg=$2 defs=$3
  shift 3
  {
    echo "#version 450"
    if [ "$sg" = 1 ]; then
      printf '#extension GL_KHR_shader_subgroup_basic : require\n'
      printf '#extension GL_KHR_shader_subgroup_arithmetic : require\n#define SUBGROUP_SCAN\n'
    fi
    echo "#define TILE 16"
    echo "#define BTILE $BTILE"
    printf '%b' "$defs"
    cat "$S/common.glsl"
    for p in "$@"; do cat "$S/$p"; done
  } > "$work/$name.comp"
  if glslangValidator "$work/$name.comp" > "$work/$name.log" 2>&1; then
    echo "ok   $name (blend tile $BTILE)"
  else
    echo "FAIL $name (blend tile $BTILE)"; grep -E "ERROR" "$work/$name.log" | head -5; status=1
  fi
}
for BTILE in 8 16; do
build bind_faces 0 '' bind_faces.comp
build bind_gaussians 0 '' bind_gaussians.comp
build preprocess 0 '' preprocess.comp
build scan_flags 0 '#define SCAN_BLOCKS\n#define INPUT_FLAGS\n' group_scan.glsl scan.comp
build scan_gather 0 '#define SCAN_BLOCKS\n' group_scan.glsl scan.comp
build scan_single 0 '#define SCAN_SINGLE\n' group_scan.glsl scan.comp
build scan_compact 0 '#define SCAN_COMPACT\n' group_scan.glsl scan.comp
build scan_emit 0 '#define SCAN_EMIT\n' group_scan.glsl scan.comp
build radix_hist 0 '#define RADIX_HIST\n' group_scan.glsl radix.comp
build radix_scatter 0 '#define RADIX_SCATTER\n' group_scan.glsl radix.comp
build ranges 0 '' ranges.comp
build raster 0 '' raster.comp
build scan_single_subgroup 1 '#define SCAN_SINGLE\n' group_scan.glsl scan.comp
build radix_scatter_subgroup 1 '#define RADIX_SCATTER\n' group_scan.glsl radix.comp
done
exit $status
