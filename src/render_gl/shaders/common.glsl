// Shared declarations of every pass. The C++ side prepends "#version 450" and the #defines of
// the program variant. TILE comes from render::kTileSize, so CPU and GL agree on the
// reference's tile rectangles; BTILE (8 or 16) is the size of the blend tiles, the lists the
// blend pass walks: smaller lists per pixel, an exact refinement of the reference's tiles.

// A projected Gaussian (std430: four vec4s).
struct Splat {
  vec2 uv;             // pixel-space mean (reference's integer-pixel convention)
  uvec2 box;           // pixels [x0, x1) x [y0, y1) where alpha can reach 1/255, 16 bits each
  vec4 conic_opacity;  // conic A, B, C (inverse 2D covariance), opacity
  vec4 color;          // SH colour, level of the tile test (2 ln(255 o) + 0.2 %)
  ivec4 rect;          // blend tiles [x0, x1) x [y0, y1) of the pixel box
};

// Slots of the Counts buffer, written on the GPU and read back with the frame.
#define COUNT_VISIBLE 0
#define COUNT_PAIRS 1
#define COUNT_NON_FINITE 2
#define COUNT_EVALUATIONS 3

// Work-group barrier that also orders shared-memory writes (barrier() alone does for shared
// variables in recent GLSL specs; the explicit memory barrier costs nothing and keeps older
// drivers honest).
void GroupSync() {
  memoryBarrierShared();
  barrier();
}

// Bit test instead of isinf/isnan, which compilers may fold away under fast maths.
bool Finite(float x) { return (floatBitsToUint(x) & 0x7f800000u) != 0x7f800000u; }

// Whether the ellipse {A dx^2 + 2 B dx dy + C dy^2 <= level} around the mean (u, v), where alpha
// can reach 1/255, meets the pixels of blend tile (tx, ty) widened by a pixel: the minimum of the
// quadratic over that rectangle, which lies at the mean or on an edge. Tiles that fail hold no
// pixel the reference would blend (the margins match the CPU renderer's row chords), so
// skipping them is exact.
bool EllipseMeetsTile(vec2 uv, vec3 conic, float level, int tx, int ty) {
  vec2 lo = vec2(float(tx * BTILE) - 1.0, float(ty * BTILE) - 1.0);
  vec2 hi = lo + vec2(float(BTILE) + 1.0);
  if (all(greaterThanEqual(uv, lo)) && all(lessThanEqual(uv, hi))) return true;
  // d = mean - pixel over the rectangle: dx in [u - hi.x, u - lo.x], dy likewise.
  vec2 dlo = uv - hi, dhi = uv - lo;
  float a = conic.x, b = conic.y, c = conic.z;
  float best = 3.4e38;
  for (int e = 0; e < 2; ++e) {
    float dx = e == 0 ? dlo.x : dhi.x;  // vertical edges: best dy = -b dx / c
    float dy = clamp(-b * dx / c, dlo.y, dhi.y);
    best = min(best, a * dx * dx + 2.0 * b * dx * dy + c * dy * dy);
    dy = e == 0 ? dlo.y : dhi.y;  // horizontal edges: best dx = -b dy / a
    dx = clamp(-b * dy / a, dlo.x, dhi.x);
    best = min(best, a * dx * dx + 2.0 * b * dx * dy + c * dy * dy);
  }
  return best <= level;
}
