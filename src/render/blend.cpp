// Per-pixel front-to-back blending of one 16x16 tile, in the exact test order of the reference:
// skip if power > 0; alpha = min(0.99, o * exp(power)); skip if alpha < 1/255; stop (without
// blending) if T * (1 - alpha) < 1e-4; else C += c * alpha * T, T *= 1 - alpha.
// A stopped pixel keeps t_final and gets t = 0, so later splats change nothing there.
#include <cmath>

// GCC 12 reports the AVX-512 intrinsics' internal _mm512_undefined_ps() as maybe-uninitialized.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <immintrin.h>

#include "cpu_internal.h"

namespace splatcast::render::cpu {
namespace {
constexpr float kAlphaMin = 1.0f / 255.0f;
constexpr float kAlphaMax = 0.99f;
constexpr float kTMin = 1e-4f;

// A tile's splats lie scattered over the depth-sorted array: fetch a few list entries ahead.
constexpr int kPrefetch = 12;
inline void Prefetch(const Splat* g) {
  __builtin_prefetch(g);
  __builtin_prefetch(reinterpret_cast<const char*>(g) + sizeof(Splat) - 1);
}

void InitTile(int w, int h, TileState* s) {
  for (int i = 0; i < 256; ++i) {
    bool inside = (i & 15) < w && (i >> 4) < h;
    s->t[i] = inside ? 1.0f : 0.0f;  // padding pixels start stopped
    s->t_final[i] = 0.0f;
    s->r[i] = s->g[i] = s->b[i] = 0.0f;
  }
}
}  // namespace

int64_t BlendTileScalar(const Splat* splats, const uint32_t* order, int count, int ox, int oy,
                        int w, int h, TileState* s) {
  InitTile(w, h, s);
  int alive = w * h;
  int64_t evals = 0;
  for (int n = 0; n < count && alive > 0; ++n) {
    const Splat& g = splats[order[n]];
    int ys = g.y0 > oy ? g.y0 - oy : 0, ye = g.y1 - oy < h ? g.y1 - oy : h;
    int xs = g.x0 > ox ? g.x0 - ox : 0, xe = g.x1 - ox < w ? g.x1 - ox : w;
    const float inv_a = 1.0f / g.con_a();
    for (int y = ys; y < ye; ++y) {
      const float dy = g.v - float(oy + y);
      int x0, x1;
      if (!RowSpan(g, dy, inv_a, ox, xs, xe, &x0, &x1)) continue;
      for (int x = x0; x < x1; ++x) {
        const int i = y * 16 + x;
        if (s->t[i] == 0.0f) continue;
        ++evals;
        const float dx = g.u - float(ox + x);
        const float power = -0.5f * (g.con_a() * dx * dx + g.con_c * dy * dy) - g.con_b * dx * dy;
        if (power > 0.0f) continue;
        const float alpha = std::fmin(kAlphaMax, g.opacity * std::exp(power));
        if (alpha < kAlphaMin) continue;
        const float t = s->t[i];
        const float next = t * (1.0f - alpha);
        if (next < kTMin) {
          s->t_final[i] = t;
          s->t[i] = 0.0f;
          --alive;
          continue;
        }
        const float wgt = alpha * t;
        s->r[i] += g.r * wgt;
        s->g[i] += g.g * wgt;
        s->b[i] += g.b * wgt;
        s->t[i] = next;
      }
    }
  }
  for (int i = 0; i < 256; ++i)
    if (s->t[i] != 0.0f) s->t_final[i] = s->t[i];
  return evals;
}

bool HasAvx2() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
}

// exp(x) for x <= 0 (Cephes expf scheme: 2^n * poly(r)); relative error ~1e-7 over the range.
__attribute__((target("avx2,fma"))) static inline __m256 ExpNonPositive(__m256 x) {
  x = _mm256_max_ps(x, _mm256_set1_ps(-87.0f));
  const __m256 n = _mm256_round_ps(_mm256_mul_ps(x, _mm256_set1_ps(1.44269504088896341f)),
                                   _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  __m256 r = _mm256_fnmadd_ps(n, _mm256_set1_ps(0.693359375f), x);
  r = _mm256_fnmadd_ps(n, _mm256_set1_ps(-2.12194440e-4f), r);
  __m256 p = _mm256_set1_ps(1.9875691500e-4f);
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.3981999507e-3f));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(8.3334519073e-3f));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(4.1665795894e-2f));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(1.6666665459e-1f));
  p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(5.0000001201e-1f));
  const __m256 r2 = _mm256_mul_ps(r, r);
  p = _mm256_fmadd_ps(p, r2, _mm256_add_ps(r, _mm256_set1_ps(1.0f)));
  const __m256i e = _mm256_slli_epi32(_mm256_add_epi32(_mm256_cvtps_epi32(n), _mm256_set1_epi32(127)), 23);
  return _mm256_mul_ps(p, _mm256_castsi256_ps(e));
}

// For one splat and the 16 rows of a tile, which 8-pixel vectors overlap the
// chord of its alpha >= 1/255 ellipse (see RowSpan), computed for all rows at once.
// Vector bit layout: bit r = columns 0..7 of row r, bit 16 + r = columns 8..15.
// Also writes, per row r, q[r] = -B dy and c[r] = -C dy^2 / 2, so that the blend evaluates
// power = (-A/2 dx + q) dx + c with two FMAs.
__attribute__((target("avx2,fma"))) static inline uint32_t VectorMask(const Splat& g, int ox,
                                                                     int oy, int ys, int ye,
                                                                     float q_out[16],
                                                                     float c_out[16]) {
  const __m256 row_lo = _mm256_setr_ps(0, 1, 2, 3, 4, 5, 6, 7);
  const __m256 row_hi = _mm256_setr_ps(8, 9, 10, 11, 12, 13, 14, 15);
  const __m256 v = _mm256_set1_ps(g.v - float(oy));
  const __m256 a = _mm256_set1_ps(g.con_a()), b = _mm256_set1_ps(g.con_b);
  const __m256 c = _mm256_set1_ps(g.con_c), level = _mm256_set1_ps(g.level);
  const __m256 inv_a = _mm256_set1_ps(1.0f / g.con_a());
  const __m256 u = _mm256_set1_ps(g.u - float(ox));
  const __m256 one = _mm256_set1_ps(1.0f);
  const __m256 zero = _mm256_setzero_ps();
  const __m256 eight = _mm256_set1_ps(8.0f);
  uint32_t left = 0, right = 0, rows = 0;
  for (int half = 0; half < 2; ++half) {
    const __m256 dy = _mm256_sub_ps(v, half ? row_hi : row_lo);
    const __m256 bdy = _mm256_mul_ps(b, dy);
    _mm256_store_ps(q_out + 8 * half, _mm256_sub_ps(zero, bdy));
    _mm256_store_ps(c_out + 8 * half,
                    _mm256_mul_ps(_mm256_set1_ps(-0.5f), _mm256_mul_ps(_mm256_mul_ps(c, dy), dy)));
    const __m256 cdd = _mm256_fmsub_ps(_mm256_mul_ps(c, dy), dy, level);
    const __m256 disc = _mm256_fmsub_ps(bdy, bdy, _mm256_mul_ps(a, cdd));
    const __m256 root = _mm256_sqrt_ps(_mm256_max_ps(disc, zero));
    // Columns [lo, hi] (tile-local, widened by a pixel) where the row meets the ellipse.
    const __m256 lo = _mm256_sub_ps(_mm256_fnmadd_ps(_mm256_sub_ps(root, bdy), inv_a, u), one);
    const __m256 hi = _mm256_add_ps(_mm256_fmadd_ps(_mm256_add_ps(root, bdy), inv_a, u), one);
    const __m256 ok = _mm256_cmp_ps(disc, zero, _CMP_GE_OQ);
    // Left vector: columns 0..7 meet [lo, hi] when lo < 8 and hi >= 0; right: lo < 16, hi >= 8.
    const __m256 l = _mm256_and_ps(ok, _mm256_and_ps(_mm256_cmp_ps(lo, eight, _CMP_LT_OQ),
                                                     _mm256_cmp_ps(hi, zero, _CMP_GE_OQ)));
    const __m256 r = _mm256_and_ps(
        ok, _mm256_and_ps(_mm256_cmp_ps(lo, _mm256_set1_ps(16.0f), _CMP_LT_OQ),
                          _mm256_cmp_ps(hi, eight, _CMP_GE_OQ)));
    left |= uint32_t(_mm256_movemask_ps(l)) << (8 * half);
    right |= uint32_t(_mm256_movemask_ps(r)) << (8 * half);
  }
  rows = ye >= 16 ? 0xffffu : ((1u << ye) - 1u);
  rows &= ~((1u << ys) - 1u);
  left &= rows;
  right &= rows;
  return left | (right << 16);  // bit r: left half of row r; bit 16 + r: right half
}

// AVX2: the AVX-512 scheme (see below) on 8-pixel half rows: per round of kBlendChunk splats,
// VectorMask gives each splat's half rows and row terms, the masks are transposed into per half
// row lists, and each half row is blended with its state in registers, two at a time.
struct HalfRow {
  __m256 t, cr, cg, cb, live;  // live: all-ones lanes still blending
};

__attribute__((target("avx2,fma"))) static inline __attribute__((always_inline)) void
BlendRecord8(const float* g, const float* q, const float* c, __m256 px, HalfRow* st) {
  const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f);
  const __m256 dx = _mm256_sub_ps(_mm256_set1_ps(g[0]), px);
  const __m256 power = _mm256_fmadd_ps(
      _mm256_fmadd_ps(_mm256_set1_ps(g[1]), dx, _mm256_broadcast_ss(q)), dx,
      _mm256_broadcast_ss(c));
  const __m256 alpha = _mm256_min_ps(_mm256_set1_ps(kAlphaMax),
                                     _mm256_mul_ps(_mm256_set1_ps(g[4]), ExpNonPositive(power)));
  const __m256 valid = _mm256_and_ps(
      st->live, _mm256_and_ps(_mm256_cmp_ps(power, zero, _CMP_LE_OQ),
                              _mm256_cmp_ps(alpha, _mm256_set1_ps(kAlphaMin), _CMP_GE_OQ)));
  const __m256 next = _mm256_mul_ps(st->t, _mm256_sub_ps(one, alpha));
  const __m256 ge = _mm256_cmp_ps(next, _mm256_set1_ps(kTMin), _CMP_GE_OQ);
  const __m256 blend = _mm256_and_ps(valid, ge);
  const __m256 wgt = _mm256_and_ps(blend, _mm256_mul_ps(alpha, st->t));
  st->cr = _mm256_fmadd_ps(_mm256_set1_ps(g[5]), wgt, st->cr);
  st->cg = _mm256_fmadd_ps(_mm256_set1_ps(g[6]), wgt, st->cg);
  st->cb = _mm256_fmadd_ps(_mm256_set1_ps(g[7]), wgt, st->cb);
  st->t = _mm256_blendv_ps(st->t, next, blend);
  st->live = _mm256_andnot_ps(_mm256_andnot_ps(ge, valid), st->live);  // stopped lanes leave
}

__attribute__((target("avx2,fma"))) static inline HalfRow LoadHalfRow(const TileState* s, int v,
                                                                      __m256 live) {
  const int i = (v & 15) * 16 + (v >> 4) * 8;
  return HalfRow{_mm256_load_ps(s->t + i), _mm256_load_ps(s->r + i), _mm256_load_ps(s->g + i),
                 _mm256_load_ps(s->b + i), live};
}

__attribute__((target("avx2,fma"))) static inline void StoreHalfRow(const HalfRow& st, int v,
                                                                    TileState* s, __m256* live,
                                                                    uint32_t* vec_live) {
  const int i = (v & 15) * 16 + (v >> 4) * 8;
  _mm256_store_ps(s->t + i, st.t);
  _mm256_store_ps(s->r + i, st.cr);
  _mm256_store_ps(s->g + i, st.cg);
  _mm256_store_ps(s->b + i, st.cb);
  live[v] = st.live;
  if (_mm256_movemask_ps(st.live) == 0) *vec_live &= ~(1u << v);
}

__attribute__((target("avx2,fma"))) int64_t BlendTileAvx2(const Splat* splats,
                                                          const uint32_t* order, int count,
                                                          int ox, int oy, int w, int h,
                                                          TileState* s) {
  static_assert(kBlendChunk == 64, "half-row lists are 64-bit masks over a round's splats");
  const __m256 lane = _mm256_setr_ps(0, 1, 2, 3, 4, 5, 6, 7);
  const __m256 px_half[2] = {_mm256_add_ps(_mm256_set1_ps(float(ox)), lane),
                             _mm256_add_ps(_mm256_set1_ps(float(ox + 8)), lane)};
  // Half row v: row v & 15, columns 8 (v >> 4) + [0, 8) (VectorMask's layout).
  uint32_t vec_live = 0;
  alignas(32) __m256 live[32];
  for (int v = 0; v < 32; ++v) {
    const int row = v & 15, x0 = (v >> 4) * 8;
    const __m256i cols =
        _mm256_add_epi32(_mm256_set1_epi32(x0), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
    live[v] = _mm256_castsi256_ps(_mm256_cmpgt_epi32(_mm256_set1_epi32(w), cols));
    if (row < h && x0 < w) vec_live |= 1u << v;
  }
  for (int i = 0; i < 256; i += 8) {
    _mm256_store_ps(s->t + i, _mm256_set1_ps(1.0f));
    _mm256_store_ps(s->r + i, _mm256_setzero_ps());
    _mm256_store_ps(s->g + i, _mm256_setzero_ps());
    _mm256_store_ps(s->b + i, _mm256_setzero_ps());
  }
  int64_t records = 0;
  for (int base = 0; base < count && vec_live != 0; base += kBlendChunk) {
    const int end = count - base < kBlendChunk ? count : base + kBlendChunk;
    uint64_t splats_of[32] = {};
    for (int n = base; n < end; ++n) {
      if (n + kPrefetch < count) Prefetch(splats + order[n + kPrefetch]);
      const int j = n - base;
      const Splat& g = splats[order[n]];
      const int ys = g.y0 > oy ? g.y0 - oy : 0, ye = g.y1 - oy < h ? g.y1 - oy : h;
      if (ys >= ye) continue;
      uint32_t m = VectorMask(g, ox, oy, ys, ye, s->q[j], s->c[j]) & vec_live;
      if (m == 0) continue;
      _mm256_store_ps(s->head[j], _mm256_loadu_ps(&g.u));
      for (; m != 0; m &= m - 1) splats_of[__builtin_ctz(m)] |= uint64_t(1) << j;
    }
    int vecs[32], nvecs = 0;
    for (uint32_t todo = vec_live; todo != 0; todo &= todo - 1) {
      const int v = __builtin_ctz(todo);
      if (splats_of[v] != 0) vecs[nvecs++] = v;
    }
    for (int k = 0; k < nvecs; k += 2) {
      const int va = vecs[k], vb = k + 1 < nvecs ? vecs[k + 1] : -1;
      HalfRow a = LoadHalfRow(s, va, live[va]);
      uint64_t ba = splats_of[va];
      const __m256 pxa = px_half[va >> 4];
      const int ra = va & 15;
      if (vb >= 0) {
        HalfRow b = LoadHalfRow(s, vb, live[vb]);
        uint64_t bb = splats_of[vb];
        const __m256 pxb = px_half[vb >> 4];
        const int rb = vb & 15;
        while ((ba != 0) & (bb != 0)) {
          const int ja = __builtin_ctzll(ba), jb = __builtin_ctzll(bb);
          BlendRecord8(s->head[ja], &s->q[ja][ra], &s->c[ja][ra], pxa, &a);
          BlendRecord8(s->head[jb], &s->q[jb][rb], &s->c[jb][rb], pxb, &b);
          records += 2;
          ba = _mm256_movemask_ps(a.live) ? ba & (ba - 1) : 0;
          bb = _mm256_movemask_ps(b.live) ? bb & (bb - 1) : 0;
        }
        for (; bb != 0; ++records) {
          const int jb = __builtin_ctzll(bb);
          BlendRecord8(s->head[jb], &s->q[jb][rb], &s->c[jb][rb], pxb, &b);
          bb = _mm256_movemask_ps(b.live) ? bb & (bb - 1) : 0;
        }
        StoreHalfRow(b, vb, s, live, &vec_live);
      }
      for (; ba != 0; ++records) {
        const int ja = __builtin_ctzll(ba);
        BlendRecord8(s->head[ja], &s->q[ja][ra], &s->c[ja][ra], pxa, &a);
        ba = _mm256_movemask_ps(a.live) ? ba & (ba - 1) : 0;
      }
      StoreHalfRow(a, va, s, live, &vec_live);
    }
  }
  for (int i = 0; i < 256; i += 8) _mm256_store_ps(s->t_final + i, _mm256_load_ps(s->t + i));
  return records * 8;
}

// ---------------------------------------------------------------------------------------------
// AVX-512: one 16-pixel tile row per vector, with that row's running state in registers.
// Round by round (kBlendChunk splats of the tile's front-to-back list), phase 1 finds for each
// splat the rows whose chord of the alpha >= 1/255 ellipse (see RowSpan) meets the tile, and
// keeps the splat's head (u, -A/2, o, colour) and per-row terms -B dy, -C dy^2 / 2; a 64 x 16 bit
// transpose turns the row masks into, per row, the round's splats that meet it (in list order).
// Phase 2 walks each row's splats front to back with T, C in registers: the same per-pixel
// tests in the same order as the reference, so skipping rows only drops pairs with alpha < 1/255.
// A stopped lane leaves the live mask and keeps its T (= t_final); a row ends when no lane lives.
#define SPLATCAST_TARGET_AVX512 \
  __attribute__((target("avx512f,avx512dq,avx512bw,avx512vl,avx512vbmi,fma,bmi")))

bool HasAvx512() {
  __builtin_cpu_init();
  return HasAvx2() && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
         __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl") &&
         __builtin_cpu_supports("avx512vbmi");
}

// exp(x) for x <= 0 as 2^n 2^f, n = round(x log2 e), |f| <= 1/2, 2^f by a degree-4 fit
// (relative error 3.7e-6) and 2^n by vscalefps; with the rounding of x log2 e, < 5e-6 relative
// for the powers that matter (> -6), far below the 1/255 the output resolves. preprocess.cpp's
// CullLevel margin accounts for it. No clamp needed: very negative x gives 0 (or NaN for -inf,
// which then fails the alpha >= 1/255 test), positive x is rejected by the power test.
SPLATCAST_TARGET_AVX512 static inline __m512 Exp16(__m512 x) {
  const __m512 t = _mm512_mul_ps(x, _mm512_set1_ps(1.44269504088896341f));
  const __m512 n = _mm512_roundscale_ps(t, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  const __m512 f = _mm512_sub_ps(t, n);
  __m512 p = _mm512_fmadd_ps(_mm512_set1_ps(0.009571807458996773f), f,
                             _mm512_set1_ps(0.05591800436377525f));
  p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(0.24024702608585358f));
  p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(0.6931217908859253f));
  p = _mm512_fmadd_ps(p, f, _mm512_set1_ps(1.0f));
  return _mm512_scalef_ps(p, n);
}

// One tile row's running state: transmittance, colour and the lanes still blending.
struct RowState {
  __m512 t, cr, cg, cb;
  __mmask16 live;
};

SPLATCAST_TARGET_AVX512 static inline RowState LoadRow(const TileState* s, int r, __mmask16 live) {
  return {_mm512_load_ps(s->t + 16 * r), _mm512_load_ps(s->r + 16 * r),
          _mm512_load_ps(s->g + 16 * r), _mm512_load_ps(s->b + 16 * r), live};
}

SPLATCAST_TARGET_AVX512 static inline void StoreRow(const RowState& st, int r, TileState* s) {
  _mm512_store_ps(s->t + 16 * r, st.t);
  _mm512_store_ps(s->r + 16 * r, st.cr);
  _mm512_store_ps(s->g + 16 * r, st.cg);
  _mm512_store_ps(s->b + 16 * r, st.cb);
}

// One splat on one row: the reference's per-pixel tests for 16 pixels at once. `g` holds
// (u, -A/2, -, -, o, r, g, b) (the head of a Splat), q = -B dy and c = -C dy^2 / 2 of the row.
SPLATCAST_TARGET_AVX512 static inline __attribute__((always_inline)) void BlendRecord(
    const float* g, const float* q, const float* c, __m512 px, RowState* st) {
  const __m512 zero = _mm512_setzero_ps();
  const __m512 dx = _mm512_sub_ps(_mm512_set1_ps(g[0]), px);
  const __m512 power = _mm512_fmadd_ps(
      _mm512_fmadd_ps(_mm512_set1_ps(g[1]), dx, _mm512_set1_ps(*q)), dx, _mm512_set1_ps(*c));
  const __m512 alpha = _mm512_min_ps(_mm512_set1_ps(kAlphaMax),
                                     _mm512_mul_ps(_mm512_set1_ps(g[4]), Exp16(power)));
  // valid does not depend on the running state, so only T and the live mask carry over.
  __mmask16 valid = _mm512_cmp_ps_mask(power, zero, _CMP_LE_OQ);
  valid = _mm512_mask_cmp_ps_mask(valid, alpha, _mm512_set1_ps(kAlphaMin), _CMP_GE_OQ);
  // T (1 - alpha) as T - alpha T: the same value up to one rounding, one multiply less.
  const __m512 wgt = _mm512_mul_ps(alpha, st->t);
  const __m512 next = _mm512_sub_ps(st->t, wgt);
  const __mmask16 ge = _mm512_cmp_ps_mask(next, _mm512_set1_ps(kTMin), _CMP_GE_OQ);
  const __mmask16 vl = valid & st->live;
  const __mmask16 blend = vl & ge;
  st->cr = _mm512_mask3_fmadd_ps(_mm512_set1_ps(g[5]), wgt, st->cr, blend);
  st->cg = _mm512_mask3_fmadd_ps(_mm512_set1_ps(g[6]), wgt, st->cg, blend);
  st->cb = _mm512_mask3_fmadd_ps(_mm512_set1_ps(g[7]), wgt, st->cb, blend);
  st->t = _mm512_mask_mov_ps(st->t, blend, next);
  st->live = __mmask16(st->live & ~(vl & ~ge));  // lanes that stopped leave
}

// Tile rows blended together in phase 2 (4, 6 and 8 measured alike; 2 is ~20 % slower).
constexpr int kGroup = 4;
inline bool AllNonZero(const uint64_t (&b)[kGroup]) {
  bool all = true;
  for (int q = 0; q < kGroup; ++q) all &= b[q] != 0;
  return all;
}

SPLATCAST_TARGET_AVX512 int64_t BlendTileAvx512(const Splat* splats, const uint32_t* order,
                                                 int count, int ox, int oy, int w, int h,
                                                 TileState* s) {
  static_assert(kBlendChunk == 64, "row lists are 64-bit masks over a round's splats");
  const __m512 lane = _mm512_setr_ps(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  const __m512 px = _mm512_add_ps(_mm512_set1_ps(float(ox)), lane);  // pixel x of each lane
  const __m512 py = _mm512_add_ps(_mm512_set1_ps(float(oy)), lane);  // pixel y of each row
  const __m512 zero = _mm512_setzero_ps(), one = _mm512_set1_ps(1.0f);
  const __m512 width = _mm512_set1_ps(float(w));
  const __mmask16 lanes = __mmask16(w >= 16 ? 0xffffu : (1u << w) - 1u);
  uint32_t rows_live = h >= 16 ? 0xffffu : (1u << h) - 1u;
  __mmask16 live[16];
  for (int r = 0; r < 16; ++r) {
    live[r] = lanes;
    _mm512_store_ps(s->t + 16 * r, one);
    _mm512_store_ps(s->r + 16 * r, zero);
    _mm512_store_ps(s->g + 16 * r, zero);
    _mm512_store_ps(s->b + 16 * r, zero);
  }
  // Per round: splat j's head (8 floats), its per-row q and c (16 each), and which rows it meets.
  float (*head)[8] = s->head;
  float (*qs)[16] = s->q;
  float (*cs)[16] = s->c;
  alignas(64) uint16_t row_mask[kBlendChunk];
  int64_t records = 0;
  for (int base = 0; base < count && rows_live != 0; base += kBlendChunk) {
    const int end = count - base < kBlendChunk ? count : base + kBlendChunk;
    // Phase 1: rows of each splat that can reach alpha >= 1/255.
    for (int n = base; n < end; ++n) {
      if (n + kPrefetch < count) Prefetch(splats + order[n + kPrefetch]);
      const int j = n - base;
      row_mask[j] = 0;
      const Splat& g = splats[order[n]];
      const int ys = g.y0 > oy ? g.y0 - oy : 0, ye = g.y1 - oy < 16 ? g.y1 - oy : 16;
      if (ys >= ye) continue;
      const uint32_t rows =
          ((ye >= 16 ? 0xffffu : (1u << ye) - 1u) & ~((1u << ys) - 1u)) & rows_live;
      if (rows == 0) continue;
      const __m512 dy = _mm512_sub_ps(_mm512_set1_ps(g.v), py);
      const __m512 bdy = _mm512_mul_ps(_mm512_set1_ps(g.con_b), dy);
      const __m512 cdy = _mm512_mul_ps(_mm512_set1_ps(g.con_c), dy);
      const float a = g.con_a();
      const __m512 cdd = _mm512_fmsub_ps(cdy, dy, _mm512_set1_ps(g.level));
      const __m512 disc = _mm512_fmsub_ps(bdy, bdy, _mm512_mul_ps(_mm512_set1_ps(a), cdd));
      const __m512 root = _mm512_sqrt_ps(_mm512_max_ps(disc, zero));
      const __m512 inv_a = _mm512_set1_ps(1.0f / a);
      const __m512 ul = _mm512_set1_ps(g.u - float(ox));
      // Tile-local columns [lo, hi] (widened by a pixel) where the row meets the ellipse.
      const __m512 lo = _mm512_sub_ps(_mm512_fnmadd_ps(_mm512_sub_ps(root, bdy), inv_a, ul), one);
      const __m512 hi = _mm512_add_ps(_mm512_fmadd_ps(_mm512_add_ps(root, bdy), inv_a, ul), one);
      __mmask16 m = _mm512_mask_cmp_ps_mask(__mmask16(rows), disc, zero, _CMP_GE_OQ);
      m = _mm512_mask_cmp_ps_mask(m, lo, width, _CMP_LT_OQ);
      m = _mm512_mask_cmp_ps_mask(m, hi, zero, _CMP_GE_OQ);
      row_mask[j] = uint16_t(m);
      _mm256_store_ps(head[j], _mm256_loadu_ps(&g.u));
      _mm512_store_ps(qs[j], _mm512_sub_ps(zero, bdy));
      _mm512_store_ps(cs[j], _mm512_mul_ps(_mm512_set1_ps(-0.5f), _mm512_mul_ps(cdy, dy)));
    }
    // Transpose: bit j of splats[r] says splat j of the round meets row r.
    const int used = end - base;
    for (int j = used; j < kBlendChunk; ++j) row_mask[j] = 0;
    const __m512i m_lo = _mm512_load_si512(row_mask), m_hi = _mm512_load_si512(row_mask + 32);
    uint64_t splats_of[16];
    for (int r = 0; r < 16; ++r) {
      const __m512i bit = _mm512_set1_epi16(short(1 << r));
      splats_of[r] = uint64_t(_mm512_test_epi16_mask(m_lo, bit)) |
                     (uint64_t(_mm512_test_epi16_mask(m_hi, bit)) << 32);
    }
    // Phase 2: blend each row's splats front to back, kGroup rows at a time so that their
    // dependency chains (T -> next -> T) overlap; leftovers two at a time, then one.
    int rows[16], nrows = 0;
    for (uint32_t todo = rows_live; todo != 0; todo &= todo - 1) {
      const int r = __builtin_ctz(todo);
      if (splats_of[r] != 0) rows[nrows++] = r;
    }
    for (int k = 0; k < nrows; k += kGroup) {
      const int n = nrows - k < kGroup ? nrows - k : kGroup;
      RowState st[kGroup];
      uint64_t bits[kGroup] = {};
      int rr[kGroup] = {};
      for (int q = 0; q < n; ++q) {
        rr[q] = rows[k + q];
        st[q] = LoadRow(s, rr[q], live[rr[q]]);
        bits[q] = splats_of[rr[q]];
      }
      while (AllNonZero(bits)) {
        for (int q = 0; q < kGroup; ++q) {
          const int j = __builtin_ctzll(bits[q]);
          BlendRecord(head[j], &qs[j][rr[q]], &cs[j][rr[q]], px, &st[q]);
          bits[q] = st[q].live ? bits[q] & (bits[q] - 1) : 0;  // a row whose last lane stopped is done
        }
        records += kGroup;
      }
      // Leftovers: pair up the rows that still have splats.
      int left[kGroup], nleft = 0;
      for (int q = 0; q < n; ++q)
        if (bits[q] != 0) left[nleft++] = q;
      int p = 0;
      for (; p + 1 < nleft; p += 2) {
        RowState& a = st[left[p]];
        RowState& b = st[left[p + 1]];
        uint64_t& ba = bits[left[p]];
        uint64_t& bb = bits[left[p + 1]];
        const int ra = rr[left[p]], rb = rr[left[p + 1]];
        while ((ba != 0) & (bb != 0)) {
          const int ja = __builtin_ctzll(ba), jb = __builtin_ctzll(bb);
          BlendRecord(head[ja], &qs[ja][ra], &cs[ja][ra], px, &a);
          BlendRecord(head[jb], &qs[jb][rb], &cs[jb][rb], px, &b);
          records += 2;
          ba = a.live ? ba & (ba - 1) : 0;
          bb = b.live ? bb & (bb - 1) : 0;
        }
      }
      for (int q = 0; q < n; ++q) {
        for (; bits[q] != 0; ++records) {
          const int j = __builtin_ctzll(bits[q]);
          BlendRecord(head[j], &qs[j][rr[q]], &cs[j][rr[q]], px, &st[q]);
          bits[q] = st[q].live ? bits[q] & (bits[q] - 1) : 0;
        }
        StoreRow(st[q], rr[q], s);
        live[rr[q]] = st[q].live;
        if (st[q].live == 0) rows_live &= ~(1u << rr[q]);
      }
    }
  }
  for (int i = 0; i < 256; i += 16) _mm512_store_ps(s->t_final + i, _mm512_load_ps(s->t + i));
  return records * 16;
}

// 8-bit output of a finished tile: out = C + T bg, clamped to [0, 1], floor(255 x + 0.5), as
// To8 in cpu_renderer.cpp (the add is a rounded intrinsic, so it is never fused into an FMA).
SPLATCAST_TARGET_AVX512 static inline __m128i To8x16(__m512 x) {
  x = _mm512_min_ps(_mm512_max_ps(x, _mm512_setzero_ps()), _mm512_set1_ps(1.0f));
  const __m512 y = _mm512_add_round_ps(_mm512_mul_ps(x, _mm512_set1_ps(255.0f)),
                                       _mm512_set1_ps(0.5f),
                                       _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  return _mm512_cvtepi32_epi8(_mm512_cvttps_epi32(y));
}

SPLATCAST_TARGET_AVX512 void WriteTileImageAvx512(const TileState* s, int w, int h,
                                                  const float bg[3], int channels, uint8_t* dst,
                                                  size_t row_bytes) {
  const __m512 one = _mm512_set1_ps(1.0f);
  const __m512 br = _mm512_set1_ps(bg[0]), bgg = _mm512_set1_ps(bg[1]), bb = _mm512_set1_ps(bg[2]);
  // Byte k of the output takes channel k % channels of pixel k / channels.
  alignas(64) uint8_t index[64];
  for (int k = 0; k < 64; ++k) index[k] = uint8_t((k % channels) * 16 + k / channels);
  const __m512i perm = _mm512_load_si512(index);
  const uint64_t bytes = uint64_t(w) * uint64_t(channels);
  const __mmask64 store = bytes >= 64 ? ~__mmask64(0) : (__mmask64(1) << bytes) - 1;
  for (int y = 0; y < h; ++y) {
    const __m512 t = _mm512_load_ps(s->t_final + 16 * y);
    __m512i all = _mm512_castsi128_si512(To8x16(_mm512_fmadd_ps(t, br, _mm512_load_ps(s->r + 16 * y))));
    all = _mm512_inserti32x4(all, To8x16(_mm512_fmadd_ps(t, bgg, _mm512_load_ps(s->g + 16 * y))), 1);
    all = _mm512_inserti32x4(all, To8x16(_mm512_fmadd_ps(t, bb, _mm512_load_ps(s->b + 16 * y))), 2);
    if (channels == 4) all = _mm512_inserti32x4(all, To8x16(_mm512_sub_ps(one, t)), 3);
    _mm512_mask_storeu_epi8(dst + size_t(y) * row_bytes, store, _mm512_permutexvar_epi8(perm, all));
  }
}

}  // namespace splatcast::render::cpu
