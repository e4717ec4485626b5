// Per-tile [start, end) in the tile-sorted pair list (reference spec A.4); tiles without pairs
// keep the [0, 0) the buffer was cleared to.
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Keys { uint tile_keys[]; };
layout(std430, binding = 1) writeonly buffer Ranges { uvec2 ranges[]; };
layout(std430, binding = 5) buffer Counts { uint counts[]; };
uniform uint u_pair_cap;
uniform uint u_tiles;

void main() {
  uint n = min(counts[COUNT_PAIRS], u_pair_cap);
  uint i = gl_GlobalInvocationID.x;
  if (i >= n) return;
  uint tile = tile_keys[i];
  if (tile >= u_tiles) return;  // padding of the emit pass
  if (i == 0u || tile_keys[i - 1u] != tile) ranges[tile].x = i;
  if (i + 1u == n || tile_keys[i + 1u] != tile) ranges[tile].y = i + 1u;
}
