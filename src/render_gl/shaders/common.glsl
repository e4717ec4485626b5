// Shared declarations of every pass. The C++ side prepends "#version 450" and the #defines of
// the program variant (TILE comes from render::kTileSize, so CPU and GL agree).

// A projected Gaussian (std430: four vec4s).
struct Splat {
  vec2 uv;             // pixel-space mean (reference's integer-pixel convention)
  uvec2 box;           // pixels [x0, x1) x [y0, y1) where alpha can reach 1/255, 16 bits each
  vec4 conic_opacity;  // conic A, B, C (inverse 2D covariance), opacity
  vec4 color;          // SH colour, unused
  ivec4 rect;          // tiles [x0, x1) x [y0, y1) where alpha can reach 1/255
};

// Slots of the Counts buffer, written on the GPU and read back with the frame.
#define COUNT_VISIBLE 0
#define COUNT_PAIRS 1
#define COUNT_NON_FINITE 2
#define COUNT_EVALUATIONS 3

// Bit test instead of isinf/isnan, which compilers may fold away under fast maths.
bool Finite(float x) { return (floatBitsToUint(x) & 0x7f800000u) != 0x7f800000u; }
