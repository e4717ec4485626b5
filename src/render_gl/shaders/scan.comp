// Prefix sums in three steps: per block of 2048 values (SCAN_BLOCKS), over the block sums in one
// work group (SCAN_SINGLE, also the radix sort's histogram scan), then a consumer that adds the
// block offsets: SCAN_COMPACT writes the visible Gaussians' depth keys in index order,
// SCAN_EMIT writes one (tile, Gaussian) pair per touched tile in depth order.
layout(local_size_x = 256) in;
#define ITEMS 8u
#define BLOCK 2048u

layout(std430, binding = 5) buffer Counts { uint counts[]; };
uniform uint u_n;          // element count when u_count_slot < 0
uniform int u_count_slot;  // Counts slot holding the element count, or -1
uniform uint u_cap;        // upper bound of the element count (buffer capacity)

uint ElementCount() { return u_count_slot < 0 ? u_n : min(counts[u_count_slot], u_cap); }

#if defined(SCAN_BLOCKS)
layout(std430, binding = 0) readonly buffer Values { uint values[]; };
layout(std430, binding = 1) readonly buffer Index { uint index[]; };
layout(std430, binding = 2) writeonly buffer Prefix { uint prefix[]; };
layout(std430, binding = 3) writeonly buffer Sums { uint block_sums[]; };

uint Value(uint i) {
#if defined(INPUT_FLAGS)
  return values[i] != 0u ? 1u : 0u;  // visible or not
#else
  return values[index[i]];  // tiles touched by the i-th Gaussian in depth order
#endif
}

void main() {
  uint n = ElementCount();
  uint base = gl_WorkGroupID.x * BLOCK + gl_LocalInvocationIndex * ITEMS;
  uint v[ITEMS];
  uint sum = 0u;
  for (uint j = 0u; j < ITEMS; ++j) {
    v[j] = base + j < n ? Value(base + j) : 0u;
    sum += v[j];
  }
  uint total;
  uint run = GroupExclusiveScan(sum, total);
  for (uint j = 0u; j < ITEMS; ++j) {
    if (base + j < n) prefix[base + j] = run;
    run += v[j];
  }
  if (gl_LocalInvocationIndex == 0u) block_sums[gl_WorkGroupID.x] = total;
}

#elif defined(SCAN_SINGLE)
layout(std430, binding = 3) buffer Sums { uint data[]; };
uniform uint u_block;     // elements per block of the first step
uniform uint u_mult;      // entries per block (1; 16 for radix histograms)
uniform int u_total_slot; // Counts slot for the grand total, or -1

void main() {
  uint n = ElementCount();
  uint len = ((n + u_block - 1u) / u_block) * u_mult;
  uint carry = 0u;
  for (uint chunk = 0u; chunk < len; chunk += BLOCK) {
    uint base = chunk + gl_LocalInvocationIndex * ITEMS;
    uint v[ITEMS];
    uint sum = 0u;
    for (uint j = 0u; j < ITEMS; ++j) {
      v[j] = base + j < len ? data[base + j] : 0u;
      sum += v[j];
    }
    uint total;
    uint run = GroupExclusiveScan(sum, total) + carry;
    for (uint j = 0u; j < ITEMS; ++j) {
      if (base + j < len) data[base + j] = run;
      run += v[j];
    }
    carry += total;
  }
  if (gl_LocalInvocationIndex == 0u && u_total_slot >= 0) counts[u_total_slot] = carry;
}

#elif defined(SCAN_COMPACT)
layout(std430, binding = 0) readonly buffer Touched { uint touched[]; };
layout(std430, binding = 2) readonly buffer Prefix { uint prefix[]; };
layout(std430, binding = 3) readonly buffer Sums { uint block_sums[]; };
layout(std430, binding = 6) readonly buffer Depth { uint depth_bits[]; };
layout(std430, binding = 7) writeonly buffer Keys { uint keys[]; };
layout(std430, binding = 8) writeonly buffer Vals { uint vals[]; };

void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= ElementCount() || touched[i] == 0u) return;
  uint pos = prefix[i] + block_sums[i / BLOCK];
  keys[pos] = depth_bits[i];
  vals[pos] = i;
}

#elif defined(SCAN_EMIT)
layout(std430, binding = 1) readonly buffer Index { uint order[]; };  // Gaussians in depth order
layout(std430, binding = 2) readonly buffer Prefix { uint prefix[]; };
layout(std430, binding = 3) readonly buffer Sums { uint block_sums[]; };
layout(std430, binding = 4) readonly buffer Splats { Splat splats[]; };
layout(std430, binding = 7) writeonly buffer Keys { uint tile_keys[]; };
layout(std430, binding = 8) writeonly buffer Vals { uint pair_vals[]; };
uniform uint u_tiles_x;
uniform uint u_tiles;  // tile count: the sentinel key
uniform uint u_pair_cap;

void main() {
  uint s = gl_GlobalInvocationID.x;
  if (s >= ElementCount()) return;
  uint off = prefix[s] + block_sums[s / BLOCK];
  uint g = order[s];
  uint end = s + 1u < ElementCount() ? prefix[s + 1u] + block_sums[(s + 1u) / BLOCK] : counts[COUNT_PAIRS];
  Splat sp = splats[g];
  ivec4 r = sp.rect;
  // The preprocess pass counted these tiles with the same test; should a compiler round one
  // borderline test differently, extra tiles are dropped and missing ones padded with the
  // sentinel tile id u_tiles (sorted last, ignored): both only concern tiles without a pixel
  // of alpha >= 1/255.
  for (int ty = r.y; ty < r.w; ++ty) {
    for (int tx = r.x; tx < r.z; ++tx) {
      if (off >= end || !EllipseMeetsTile(sp.uv, sp.conic_opacity.xyz, sp.color.w, tx, ty)) continue;
      if (off < u_pair_cap) {  // an overflow is detected on the CPU, which grows and renders again
        tile_keys[off] = uint(ty) * u_tiles_x + uint(tx);
        pair_vals[off] = g;
      }
      ++off;
    }
  }
  for (; off < end; ++off) {
    if (off < u_pair_cap) {
      tile_keys[off] = u_tiles;
      pair_vals[off] = g;
    }
  }
}
#endif
