// Private types shared by the CPU renderer's stages (preprocess, bin, blend).
#pragma once

#include <cstdint>

#include <splatcast/scene/gaussian_cloud.h>

namespace splatcast::render::cpu {

struct Splat;
inline constexpr uint32_t kCulled = 0xffffffffu;
inline constexpr int kTile = 16;

// Camera and image constants of one frame, for the preprocess loops.
struct PreprocessParams {
  float w[9];       // world-to-camera rotation, row-major
  float t[3];       // world-to-camera translation
  float campos[3];  // camera centre (SH directions)
  float fx, fy;
  float ox, oy;     // cx - 0.5, cy - 0.5: the reference's integer-pixel convention
  float lim_x, lim_y;  // 1.3 tan(fov/2)
  float grid_x, grid_y;  // tiles per row / column
  int width, height;
  float modifier;   // scale modifier
  bool alpha_cull;  // trim boxes and rows to where alpha can reach 1/255 (exact; see Splat)
};

// Writes splats[i] and keys[i] (float bits of the view depth, or kCulled) for i in [begin, end).
// Returns how many Gaussians were skipped for NaN/Inf attributes.
int64_t PreprocessScalar(const PreprocessParams& p, const scene::GaussianCloud& cloud,
                         int64_t begin, int64_t end, Splat* splats, uint32_t* keys);
int64_t PreprocessAvx2(const PreprocessParams& p, const scene::GaussianCloud& cloud,
                       int64_t begin, int64_t end, Splat* splats, uint32_t* keys);

// A projected Gaussian, ready to blend. The pixel box [x0, x1) x [y0, y1) is the part of its
// 3-sigma tile rectangle where alpha can still reach 1/255 (outside, the reference skips every
// pixel anyway), clipped to the image. The first 32 bytes are the AVX-512 blend's splat head
// (con_b, con_c unused there; see BlendTileAvx512).
struct alignas(16) Splat {
  float u;           // pixel-space mean, in the reference's integer-pixel convention
  float pa;          // -A / 2, A = con_a (exact: con_a = -2 pa)
  float con_b, con_c;  // conic (inverse 2D covariance) off-diagonal and yy terms
  float opacity;
  float r, g, b;
  float v;
  float level;       // alpha >= 1/255 needs quad form <= 2 ln(255 o); level adds the margins
  int16_t x0, x1, y0, y1;
  float con_a() const { return -2.0f * pa; }
};
static_assert(sizeof(Splat) == 48);

// Splats per round of the AVX-512 blend (a row's splats of a round are one 64-bit mask).
inline constexpr int kBlendChunk = 64;

// Per-tile accumulation state, kTileSize x kTileSize pixels, row-major, plus the AVX-512
// blend's per-round splat data.
struct alignas(64) TileState {
  float t[256];        // running transmittance (scalar / AVX2: 0 once the pixel stopped)
  float t_final[256];  // final transmittance: at the stop, or after the last splat
  float r[256], g[256], b[256];
  alignas(64) float head[kBlendChunk][8];  // per splat of a round: u, -A/2, -, -, o, r, g, b
  alignas(64) float q[kBlendChunk][16];    // per splat and row: -B dy
  alignas(64) float c[kBlendChunk][16];    // per splat and row: -C dy^2 / 2
};

// Blends splats[order[0..count)] (front to back) into a fresh tile whose origin is (ox, oy) and
// whose valid size is w x h; leaves t_final, r, g, b. Returns the pixel evaluations done,
// counting every SIMD lane.
int64_t BlendTileScalar(const Splat* splats, const uint32_t* order, int count, int ox, int oy,
                        int w, int h, TileState* state);
int64_t BlendTileAvx2(const Splat* splats, const uint32_t* order, int count, int ox, int oy,
                      int w, int h, TileState* state);
int64_t BlendTileAvx512(const Splat* splats, const uint32_t* order, int count, int ox, int oy,
                        int w, int h, TileState* state);

// Columns [*x0, *x1) (tile-local, within [xs, xe)) of row offset dy = v - py where the splat can
// reach alpha >= 1/255: the chord of the ellipse A dx^2 + 2 B dx dy + C dy^2 <= level, widened
// by a pixel. Returns false when the row misses the ellipse.
inline bool RowSpan(const Splat& g, float dy, float inv_a, int ox, int xs, int xe, int* x0,
                    int* x1) {
  const float bdy = g.con_b * dy;
  const float disc = bdy * bdy - g.con_a() * (g.con_c * dy * dy - g.level);
  if (!(disc >= 0.0f)) return false;
  const float root = __builtin_sqrtf(disc);
  // dx = u - px in [(-bdy - root) / A, (-bdy + root) / A]  =>  px in [u - hi, u - lo].
  const float lo = g.u - (root - bdy) * inv_a - 1.0f - float(ox);
  const float hi = g.u + (root + bdy) * inv_a + 1.0f - float(ox);
  int a = lo > float(xs) ? int(__builtin_ceilf(lo)) : xs;
  int b = hi < float(xe - 1) ? int(__builtin_floorf(hi)) + 1 : xe;
  if (a >= b) return false;
  *x0 = a;
  *x1 = b;
  return true;
}
// The 8-bit RGB / RGBA pixels of a finished tile (t_final, r, g, b) over `bg`, into dst (the
// tile's top-left pixel, rows row_bytes apart), with RenderTarget::image's rounding.
void WriteTileImageAvx512(const TileState* s, int w, int h, const float bg[3], int channels,
                          uint8_t* dst, size_t row_bytes);

bool HasAvx2();
bool HasAvx512();  // avx512 f, dq, bw, vl and vbmi

}  // namespace splatcast::render::cpu
