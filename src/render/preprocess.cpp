// Per-Gaussian preprocessing (reference spec A.3): near cull, 3D covariance, EWA projection with
// the 1.3 tan clamp, +0.3 dilation, conic, 3-sigma radius, tile rectangle, the alpha >= 1/255
// box, and the SH colour. A scalar loop and an AVX2 loop (8 Gaussians at a time) with the same
// steps and rounding order up to FMA contraction.
#include <algorithm>
#include <bit>
#include <cmath>

#include <immintrin.h>

#include <Eigen/Core>

#include "cpu_internal.h"
#include "sh.h"

namespace splatcast::render::cpu {
namespace {

// The quad-form level beyond which the blend's alpha is certainly < 1/255, from the exact
// level0 = 2 ln(255 o): 0.2 % relative, plus the blend's float error on the power, which grows
// with the magnitude of its terms inside the box (<= 2 level k + A + C, k = a c / det being the
// conic's conditioning 1 / (1 - rho^2)), plus the exp approximations (< 5e-6 relative, so
// < 1e-5 on the quad form).
// Without alpha culling: infinity, so that the box is the whole tile rectangle and every row of
// every tile is evaluated, as in the reference.
inline float CullLevel(float level0, float a, float c, float det_inv, bool cull) {
  if (!cull) return INFINITY;
  const float k = a * c * det_inv;
  return level0 * 1.002f + 4e-6f * (2.0f * level0 * k + (a + c) * det_inv) + 1.2e-5f;
}

__attribute__((target("avx2,fma"))) inline __m256 CullLevel8(__m256 level0, __m256 a, __m256 c,
                                                             __m256 det_inv) {
  const __m256 k = _mm256_mul_ps(_mm256_mul_ps(a, c), det_inv);
  const __m256 terms = _mm256_fmadd_ps(_mm256_mul_ps(_mm256_set1_ps(2.0f), level0), k,
                                       _mm256_mul_ps(_mm256_add_ps(a, c), det_inv));
  return _mm256_fmadd_ps(_mm256_set1_ps(4e-6f), terms,
                         _mm256_fmadd_ps(level0, _mm256_set1_ps(1.002f), _mm256_set1_ps(1.2e-5f)));
}

}  // namespace

int64_t PreprocessScalar(const PreprocessParams& p, const scene::GaussianCloud& cloud,
                         int64_t begin, int64_t end, Splat* splats, uint32_t* keys) {
  auto w = [&](int r, int c) { return p.w[r * 3 + c]; };
  const Eigen::Vector3f tr(p.t[0], p.t[1], p.t[2]);
  const Eigen::Vector3f campos(p.campos[0], p.campos[1], p.campos[2]);
  const float lim_x = p.lim_x, lim_y = p.lim_y, fx = p.fx, fy = p.fy, ox = p.ox, oy = p.oy;
  const float gx = p.grid_x, gy = p.grid_y, modifier = p.modifier;
  int64_t bad = 0;
    for (int64_t i = begin; i < end; ++i) {
      keys[i] = kCulled;
      const float px = cloud.pos_x[i], py = cloud.pos_y[i], pz = cloud.pos_z[i];
      // 1. Near cull (also rejects NaN depth).
      const float vx = w(0, 0) * px + w(0, 1) * py + w(0, 2) * pz + tr.x();
      const float vy = w(1, 0) * px + w(1, 1) * py + w(1, 2) * pz + tr.y();
      const float vz = w(2, 0) * px + w(2, 1) * py + w(2, 2) * pz + tr.z();
      const float sx = modifier * cloud.scale_x[i], sy = modifier * cloud.scale_y[i],
                  sz = modifier * cloud.scale_z[i];
      const float qr = cloud.rot_w[i], qx = cloud.rot_x[i], qy = cloud.rot_y[i],
                  qz = cloud.rot_z[i];
      const float op = cloud.opacity[i];
      if (!std::isfinite(vx + vy + vz + sx + sy + sz + qr + qx + qy + qz + op)) {
        if (!(std::isfinite(vx) && std::isfinite(vy) && std::isfinite(vz) && std::isfinite(sx) &&
              std::isfinite(sy) && std::isfinite(sz) && std::isfinite(qr) && std::isfinite(qx) &&
              std::isfinite(qy) && std::isfinite(qz) && std::isfinite(op))) {
          ++bad;
          continue;
        }
      }
      if (!(vz > 0.2f)) continue;
      // alpha = min(0.99, o * e^power) with power <= 0 never reaches 1/255 when o < 1/255.
      if (!(op >= 1.0f / 255.0f)) continue;
      // 2. 3D covariance R S S^T R^T (quaternion used as given, like the reference kernel).
      const float r00 = 1.f - 2.f * (qy * qy + qz * qz), r01 = 2.f * (qx * qy - qr * qz),
                  r02 = 2.f * (qx * qz + qr * qy);
      const float r10 = 2.f * (qx * qy + qr * qz), r11 = 1.f - 2.f * (qx * qx + qz * qz),
                  r12 = 2.f * (qy * qz - qr * qx);
      const float r20 = 2.f * (qx * qz - qr * qy), r21 = 2.f * (qy * qz + qr * qx),
                  r22 = 1.f - 2.f * (qx * qx + qy * qy);
      const float m00 = r00 * sx, m01 = r01 * sy, m02 = r02 * sz;
      const float m10 = r10 * sx, m11 = r11 * sy, m12 = r12 * sz;
      const float m20 = r20 * sx, m21 = r21 * sy, m22 = r22 * sz;
      const float s00 = m00 * m00 + m01 * m01 + m02 * m02;
      const float s01 = m00 * m10 + m01 * m11 + m02 * m12;
      const float s02 = m00 * m20 + m01 * m21 + m02 * m22;
      const float s11 = m10 * m10 + m11 * m11 + m12 * m12;
      const float s12 = m10 * m20 + m11 * m21 + m12 * m22;
      const float s22 = m20 * m20 + m21 * m21 + m22 * m22;
      // 3. EWA: Jacobian at the mean with x/z, y/z clamped to 1.3 tan(fov/2).
      const float txz = std::clamp(vx / vz, -lim_x, lim_x) * vz;
      const float tyz = std::clamp(vy / vz, -lim_y, lim_y) * vz;
      const float j00 = fx / vz, j02 = -fx * txz / (vz * vz);
      const float j11 = fy / vz, j12 = -fy * tyz / (vz * vz);
      // T = J * W (2x3)
      const float t00 = j00 * w(0, 0) + j02 * w(2, 0), t01 = j00 * w(0, 1) + j02 * w(2, 1),
                  t02 = j00 * w(0, 2) + j02 * w(2, 2);
      const float t10 = j11 * w(1, 0) + j12 * w(2, 0), t11 = j11 * w(1, 1) + j12 * w(2, 1),
                  t12 = j11 * w(1, 2) + j12 * w(2, 2);
      const float u0 = t00 * s00 + t01 * s01 + t02 * s02;
      const float u1 = t00 * s01 + t01 * s11 + t02 * s12;
      const float u2 = t00 * s02 + t01 * s12 + t02 * s22;
      const float v0 = t10 * s00 + t11 * s01 + t12 * s02;
      const float v1 = t10 * s01 + t11 * s11 + t12 * s12;
      const float v2 = t10 * s02 + t11 * s12 + t12 * s22;
      // 4. Low-pass dilation.
      const float a = u0 * t00 + u1 * t01 + u2 * t02 + 0.3f;
      const float b = u0 * t10 + u1 * t11 + u2 * t12;
      const float c = v0 * t10 + v1 * t11 + v2 * t12 + 0.3f;
      // 5. Inverse.
      const float det = a * c - b * b;
      if (det == 0.0f || !std::isfinite(det)) continue;
      const float det_inv = 1.0f / det;
      // 6. Radius from the larger eigenvalue, discriminant floored at 0.1.
      const float mid = 0.5f * (a + c);
      const float lambda1 = mid + std::sqrt(std::max(0.1f, mid * mid - det));
      const float radius = std::ceil(3.0f * std::sqrt(lambda1));
      // 7. Pixel mean.
      const float u = fx * vx / vz + ox;
      const float v = fy * vy / vz + oy;
      if (!std::isfinite(u) || !std::isfinite(v) || !std::isfinite(radius)) continue;
      // 8. Tile rectangle (clamped in float first so that huge values never overflow int).
      const int rx0 = int(std::clamp((u - radius) / kTile, 0.0f, gx));
      const int rx1 = int(std::clamp((u + radius + kTile - 1) / kTile, 0.0f, gx));
      const int ry0 = int(std::clamp((v - radius) / kTile, 0.0f, gy));
      const int ry1 = int(std::clamp((v + radius + kTile - 1) / kTile, 0.0f, gy));
      if (rx0 >= rx1 || ry0 >= ry1) continue;
      // Exact-output trim: outside the box of {alpha >= 1/255} every pixel is skipped anyway.
      const float level = CullLevel(2.0f * std::log(255.0f * op), a, c, det_inv, p.alpha_cull);
      const float hx = std::sqrt(level * a) * 1.001f + 1.0f;
      const float hy = std::sqrt(level * c) * 1.001f + 1.0f;
      const float fx0 = std::max(std::ceil(u - hx), float(rx0 * kTile));
      const float fx1 = std::min(std::floor(u + hx) + 1.0f, float(std::min(rx1 * kTile, p.width)));
      const float fy0 = std::max(std::ceil(v - hy), float(ry0 * kTile));
      const float fy1 = std::min(std::floor(v + hy) + 1.0f, float(std::min(ry1 * kTile, p.height)));
      if (!(fx0 < fx1 && fy0 < fy1)) continue;
      // 9. Colour from SH along the world-space viewing direction.
      float dx = px - campos.x(), dy = py - campos.y(), dz = pz - campos.z();
      const float inv_len = 1.0f / std::sqrt(dx * dx + dy * dy + dz * dz);
      dx *= inv_len;
      dy *= inv_len;
      dz *= inv_len;
      float rgb[3];
      EvalShColor(cloud, size_t(i), dx, dy, dz, rgb);
      if (!std::isfinite(rgb[0] + rgb[1] + rgb[2])) {
        ++bad;
        continue;
      }
      Splat& s = splats[i];
      s.u = u;
      s.v = v;
      s.pa = -0.5f * (c * det_inv);
      s.con_b = -b * det_inv;
      s.con_c = a * det_inv;
      s.opacity = op;
      s.r = rgb[0];
      s.g = rgb[1];
      s.b = rgb[2];
      s.level = level;
      s.x0 = int16_t(fx0);
      s.x1 = int16_t(fx1);
      s.y0 = int16_t(fy0);
      s.y1 = int16_t(fy1);
      keys[i] = std::bit_cast<uint32_t>(vz);  // positive floats order like their bits
    }
  return bad;
}

namespace {

// ln(x) for x > 0 (Cephes logf scheme), relative error ~1e-7.
__attribute__((target("avx2,fma"))) inline __m256 LogPositive(__m256 x) {
  x = _mm256_max_ps(x, _mm256_set1_ps(1e-30f));
  const __m256i bits = _mm256_castps_si256(x);
  __m256 e = _mm256_cvtepi32_ps(
      _mm256_sub_epi32(_mm256_srli_epi32(bits, 23), _mm256_set1_epi32(127)));
  __m256 m = _mm256_castsi256_ps(_mm256_or_si256(
      _mm256_and_si256(bits, _mm256_set1_epi32(0x007fffff)), _mm256_set1_epi32(0x3f800000)));
  const __m256 big = _mm256_cmp_ps(m, _mm256_set1_ps(1.41421356f), _CMP_GT_OQ);
  m = _mm256_blendv_ps(m, _mm256_mul_ps(m, _mm256_set1_ps(0.5f)), big);
  e = _mm256_add_ps(e, _mm256_and_ps(big, _mm256_set1_ps(1.0f)));
  const __m256 f = _mm256_sub_ps(m, _mm256_set1_ps(1.0f));
  const __m256 z = _mm256_mul_ps(f, f);
  __m256 y = _mm256_set1_ps(7.0376836292e-2f);
  y = _mm256_fmadd_ps(y, f, _mm256_set1_ps(-1.1514610310e-1f));
  y = _mm256_fmadd_ps(y, f, _mm256_set1_ps(1.1676998740e-1f));
  y = _mm256_fmadd_ps(y, f, _mm256_set1_ps(-1.2420140846e-1f));
  y = _mm256_fmadd_ps(y, f, _mm256_set1_ps(1.4249322787e-1f));
  y = _mm256_fmadd_ps(y, f, _mm256_set1_ps(-1.6668057665e-1f));
  y = _mm256_fmadd_ps(y, f, _mm256_set1_ps(2.0000714765e-1f));
  y = _mm256_fmadd_ps(y, f, _mm256_set1_ps(-2.4999993993e-1f));
  y = _mm256_fmadd_ps(y, f, _mm256_set1_ps(3.3333331174e-1f));
  y = _mm256_mul_ps(_mm256_mul_ps(y, f), z);
  y = _mm256_fmadd_ps(e, _mm256_set1_ps(-2.12194440e-4f), y);
  y = _mm256_fnmadd_ps(_mm256_set1_ps(0.5f), z, y);
  return _mm256_fmadd_ps(e, _mm256_set1_ps(0.693359375f), _mm256_add_ps(f, y));
}

__attribute__((target("avx2,fma"))) inline __m256 Dot3(__m256 a0, __m256 a1, __m256 a2, __m256 b0,
                                                       __m256 b1, __m256 b2) {
  return _mm256_fmadd_ps(a0, b0, _mm256_fmadd_ps(a1, b1, _mm256_mul_ps(a2, b2)));
}

// Tile index of pixel coordinate x, clamped to [0, g] before truncation (as the scalar loop).
__attribute__((target("avx2,fma"))) inline __m256 Cell(__m256 inv_tile, __m256 x, __m256 g) {
  return _mm256_round_ps(
      _mm256_min_ps(g, _mm256_max_ps(_mm256_setzero_ps(), _mm256_mul_ps(x, inv_tile))),
      _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC);
}

__attribute__((target("avx2,fma"))) inline __m256 Finite(__m256 x) {
  return _mm256_cmp_ps(_mm256_sub_ps(x, x), _mm256_setzero_ps(), _CMP_EQ_OQ);
}

}  // namespace

__attribute__((target("avx2,fma"))) int64_t PreprocessAvx2(const PreprocessParams& p,
                                                           const scene::GaussianCloud& cloud,
                                                           int64_t begin, int64_t end,
                                                           Splat* splats, uint32_t* keys) {
  int64_t bad = 0;
  const int64_t vec_end = begin + (end - begin) / 8 * 8;
  const __m256 w00 = _mm256_set1_ps(p.w[0]), w01 = _mm256_set1_ps(p.w[1]), w02 = _mm256_set1_ps(p.w[2]);
  const __m256 w10 = _mm256_set1_ps(p.w[3]), w11 = _mm256_set1_ps(p.w[4]), w12 = _mm256_set1_ps(p.w[5]);
  const __m256 w20 = _mm256_set1_ps(p.w[6]), w21 = _mm256_set1_ps(p.w[7]), w22 = _mm256_set1_ps(p.w[8]);
  const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f), two = _mm256_set1_ps(2.0f), half = _mm256_set1_ps(0.5f);
  const int deg = cloud.sh_degree;
  const size_t n_all = cloud.size();
  alignas(32) float o_u[8], o_v[8], o_a[8], o_b[8], o_c[8], o_op[8], o_r[8], o_g[8], o_bl[8],
      o_level[8], o_z[8], o_x0[8], o_x1[8], o_y0[8], o_y1[8];
  for (int64_t i = begin; i < vec_end; i += 8) {
    const __m256 px = _mm256_loadu_ps(cloud.pos_x.data() + i), py = _mm256_loadu_ps(cloud.pos_y.data() + i), pz = _mm256_loadu_ps(cloud.pos_z.data() + i);
    const __m256 mod = _mm256_set1_ps(p.modifier);
    const __m256 sx = _mm256_mul_ps(mod, _mm256_loadu_ps(cloud.scale_x.data() + i)), sy = _mm256_mul_ps(mod, _mm256_loadu_ps(cloud.scale_y.data() + i)),
                 sz = _mm256_mul_ps(mod, _mm256_loadu_ps(cloud.scale_z.data() + i));
    const __m256 qr = _mm256_loadu_ps(cloud.rot_w.data() + i), qx = _mm256_loadu_ps(cloud.rot_x.data() + i), qy = _mm256_loadu_ps(cloud.rot_y.data() + i), qz = _mm256_loadu_ps(cloud.rot_z.data() + i);
    const __m256 op = _mm256_loadu_ps(cloud.opacity.data() + i);
    const __m256 vx = _mm256_add_ps(_mm256_fmadd_ps(w00, px, _mm256_fmadd_ps(w01, py, _mm256_mul_ps(w02, pz))), _mm256_set1_ps(p.t[0]));
    const __m256 vy = _mm256_add_ps(_mm256_fmadd_ps(w10, px, _mm256_fmadd_ps(w11, py, _mm256_mul_ps(w12, pz))), _mm256_set1_ps(p.t[1]));
    const __m256 vz = _mm256_add_ps(_mm256_fmadd_ps(w20, px, _mm256_fmadd_ps(w21, py, _mm256_mul_ps(w22, pz))), _mm256_set1_ps(p.t[2]));
    __m256 finite = _mm256_and_ps(_mm256_and_ps(Finite(vx), Finite(vy)), Finite(vz));
    finite = _mm256_and_ps(finite, _mm256_and_ps(_mm256_and_ps(Finite(sx), Finite(sy)), Finite(sz)));
    finite = _mm256_and_ps(finite, _mm256_and_ps(_mm256_and_ps(Finite(qr), Finite(qx)),
                                                 _mm256_and_ps(Finite(qy), Finite(qz))));
    finite = _mm256_and_ps(finite, Finite(op));
    __m256 ok = _mm256_and_ps(finite, _mm256_cmp_ps(vz, _mm256_set1_ps(0.2f), _CMP_GT_OQ));
    ok = _mm256_and_ps(ok, _mm256_cmp_ps(op, _mm256_set1_ps(1.0f / 255.0f), _CMP_GE_OQ));
    int bad_mask = ~_mm256_movemask_ps(finite) & 0xff;
    if (_mm256_testz_ps(ok, ok)) {
      for (int l = 0; l < 8; ++l) keys[i + l] = kCulled;
      bad += __builtin_popcount(bad_mask);
      continue;
    }
    // 3D covariance.
    const __m256 yy = _mm256_mul_ps(qy, qy), zz = _mm256_mul_ps(qz, qz), xx = _mm256_mul_ps(qx, qx);
    const __m256 xy = _mm256_mul_ps(qx, qy), xz = _mm256_mul_ps(qx, qz), yz = _mm256_mul_ps(qy, qz);
    const __m256 rx = _mm256_mul_ps(qr, qx), ry = _mm256_mul_ps(qr, qy), rz = _mm256_mul_ps(qr, qz);
    const __m256 r00 = _mm256_fnmadd_ps(two, _mm256_add_ps(yy, zz), one);
    const __m256 r01 = _mm256_mul_ps(two, _mm256_sub_ps(xy, rz));
    const __m256 r02 = _mm256_mul_ps(two, _mm256_add_ps(xz, ry));
    const __m256 r10 = _mm256_mul_ps(two, _mm256_add_ps(xy, rz));
    const __m256 r11 = _mm256_fnmadd_ps(two, _mm256_add_ps(xx, zz), one);
    const __m256 r12 = _mm256_mul_ps(two, _mm256_sub_ps(yz, rx));
    const __m256 r20 = _mm256_mul_ps(two, _mm256_sub_ps(xz, ry));
    const __m256 r21 = _mm256_mul_ps(two, _mm256_add_ps(yz, rx));
    const __m256 r22 = _mm256_fnmadd_ps(two, _mm256_add_ps(xx, yy), one);
    const __m256 m00 = _mm256_mul_ps(r00, sx), m01 = _mm256_mul_ps(r01, sy), m02 = _mm256_mul_ps(r02, sz);
    const __m256 m10 = _mm256_mul_ps(r10, sx), m11 = _mm256_mul_ps(r11, sy), m12 = _mm256_mul_ps(r12, sz);
    const __m256 m20 = _mm256_mul_ps(r20, sx), m21 = _mm256_mul_ps(r21, sy), m22 = _mm256_mul_ps(r22, sz);
    const __m256 s00 = Dot3(m00, m01, m02, m00, m01, m02);
    const __m256 s01 = Dot3(m00, m01, m02, m10, m11, m12);
    const __m256 s02 = Dot3(m00, m01, m02, m20, m21, m22);
    const __m256 s11 = Dot3(m10, m11, m12, m10, m11, m12);
    const __m256 s12 = Dot3(m10, m11, m12, m20, m21, m22);
    const __m256 s22 = Dot3(m20, m21, m22, m20, m21, m22);
    // EWA Jacobian with the 1.3 tan clamp.
    const __m256 inv_z = _mm256_div_ps(one, vz);
    const __m256 limx = _mm256_set1_ps(p.lim_x), limy = _mm256_set1_ps(p.lim_y);
    const __m256 txz = _mm256_mul_ps(_mm256_min_ps(limx, _mm256_max_ps(_mm256_sub_ps(zero, limx), _mm256_div_ps(vx, vz))), vz);
    const __m256 tyz = _mm256_mul_ps(_mm256_min_ps(limy, _mm256_max_ps(_mm256_sub_ps(zero, limy), _mm256_div_ps(vy, vz))), vz);
    const __m256 fxv = _mm256_set1_ps(p.fx), fyv = _mm256_set1_ps(p.fy);
    const __m256 j00 = _mm256_mul_ps(fxv, inv_z), j11 = _mm256_mul_ps(fyv, inv_z);
    const __m256 inv_z2 = _mm256_mul_ps(inv_z, inv_z);
    const __m256 j02 = _mm256_sub_ps(zero, _mm256_mul_ps(_mm256_mul_ps(fxv, txz), inv_z2));
    const __m256 j12 = _mm256_sub_ps(zero, _mm256_mul_ps(_mm256_mul_ps(fyv, tyz), inv_z2));
    const __m256 t00 = _mm256_fmadd_ps(j00, w00, _mm256_mul_ps(j02, w20));
    const __m256 t01 = _mm256_fmadd_ps(j00, w01, _mm256_mul_ps(j02, w21));
    const __m256 t02 = _mm256_fmadd_ps(j00, w02, _mm256_mul_ps(j02, w22));
    const __m256 t10 = _mm256_fmadd_ps(j11, w10, _mm256_mul_ps(j12, w20));
    const __m256 t11 = _mm256_fmadd_ps(j11, w11, _mm256_mul_ps(j12, w21));
    const __m256 t12 = _mm256_fmadd_ps(j11, w12, _mm256_mul_ps(j12, w22));
    const __m256 u0 = Dot3(t00, t01, t02, s00, s01, s02);
    const __m256 u1 = Dot3(t00, t01, t02, s01, s11, s12);
    const __m256 u2 = Dot3(t00, t01, t02, s02, s12, s22);
    const __m256 v0 = Dot3(t10, t11, t12, s00, s01, s02);
    const __m256 v1 = Dot3(t10, t11, t12, s01, s11, s12);
    const __m256 v2 = Dot3(t10, t11, t12, s02, s12, s22);
    const __m256 a = _mm256_add_ps(Dot3(u0, u1, u2, t00, t01, t02), _mm256_set1_ps(0.3f));
    const __m256 b = Dot3(u0, u1, u2, t10, t11, t12);
    const __m256 c = _mm256_add_ps(Dot3(v0, v1, v2, t10, t11, t12), _mm256_set1_ps(0.3f));
    const __m256 det = _mm256_fmsub_ps(a, c, _mm256_mul_ps(b, b));
    ok = _mm256_and_ps(ok, _mm256_and_ps(_mm256_cmp_ps(det, zero, _CMP_NEQ_OQ), Finite(det)));
    const __m256 det_inv = _mm256_div_ps(one, det);
    const __m256 mid = _mm256_mul_ps(half, _mm256_add_ps(a, c));
    const __m256 lambda1 = _mm256_add_ps(
        mid, _mm256_sqrt_ps(_mm256_max_ps(_mm256_set1_ps(0.1f), _mm256_fmsub_ps(mid, mid, det))));
    const __m256 radius = _mm256_ceil_ps(_mm256_mul_ps(_mm256_set1_ps(3.0f), _mm256_sqrt_ps(lambda1)));
    const __m256 u = _mm256_fmadd_ps(_mm256_mul_ps(fxv, vx), inv_z, _mm256_set1_ps(p.ox));
    const __m256 v = _mm256_fmadd_ps(_mm256_mul_ps(fyv, vy), inv_z, _mm256_set1_ps(p.oy));
    ok = _mm256_and_ps(ok, _mm256_and_ps(_mm256_and_ps(Finite(u), Finite(v)), Finite(radius)));
    // Tile rectangle, clamped in float then truncated (all values are >= 0 here).
    const __m256 tile = _mm256_set1_ps(float(kTile)), inv_tile = _mm256_set1_ps(1.0f / float(kTile));
    const __m256 gx = _mm256_set1_ps(p.grid_x), gy = _mm256_set1_ps(p.grid_y);
    const __m256 t15 = _mm256_set1_ps(float(kTile - 1));
    const __m256 rx0 = Cell(inv_tile, _mm256_sub_ps(u, radius), gx);
    const __m256 rx1 = Cell(inv_tile, _mm256_add_ps(_mm256_add_ps(u, radius), t15), gx);
    const __m256 ry0 = Cell(inv_tile, _mm256_sub_ps(v, radius), gy);
    const __m256 ry1 = Cell(inv_tile, _mm256_add_ps(_mm256_add_ps(v, radius), t15), gy);
    ok = _mm256_and_ps(ok, _mm256_and_ps(_mm256_cmp_ps(rx0, rx1, _CMP_LT_OQ),
                                         _mm256_cmp_ps(ry0, ry1, _CMP_LT_OQ)));
    // Box where alpha can reach 1/255, with the same margins as the scalar loop.
    const __m256 level = p.alpha_cull
        ? CullLevel8(_mm256_mul_ps(two, LogPositive(_mm256_mul_ps(_mm256_set1_ps(255.0f), op))),
                     a, c, det_inv)
        : _mm256_set1_ps(INFINITY);
    const __m256 hx = _mm256_fmadd_ps(_mm256_sqrt_ps(_mm256_max_ps(zero, _mm256_mul_ps(level, a))), _mm256_set1_ps(1.001f), one);
    const __m256 hy = _mm256_fmadd_ps(_mm256_sqrt_ps(_mm256_max_ps(zero, _mm256_mul_ps(level, c))), _mm256_set1_ps(1.001f), one);
    const __m256 fx0 = _mm256_max_ps(_mm256_ceil_ps(_mm256_sub_ps(u, hx)), _mm256_mul_ps(rx0, tile));
    const __m256 fx1 = _mm256_min_ps(_mm256_add_ps(_mm256_floor_ps(_mm256_add_ps(u, hx)), one),
                                     _mm256_min_ps(_mm256_mul_ps(rx1, tile), _mm256_set1_ps(float(p.width))));
    const __m256 fy0 = _mm256_max_ps(_mm256_ceil_ps(_mm256_sub_ps(v, hy)), _mm256_mul_ps(ry0, tile));
    const __m256 fy1 = _mm256_min_ps(_mm256_add_ps(_mm256_floor_ps(_mm256_add_ps(v, hy)), one),
                                     _mm256_min_ps(_mm256_mul_ps(ry1, tile), _mm256_set1_ps(float(p.height))));
    ok = _mm256_and_ps(ok, _mm256_and_ps(_mm256_cmp_ps(fx0, fx1, _CMP_LT_OQ),
                                         _mm256_cmp_ps(fy0, fy1, _CMP_LT_OQ)));
    if (_mm256_testz_ps(ok, ok)) {
      for (int l = 0; l < 8; ++l) keys[i + l] = kCulled;
      bad += __builtin_popcount(bad_mask);
      continue;
    }
    // SH colour along normalize(mean - campos).
    __m256 dx = _mm256_sub_ps(px, _mm256_set1_ps(p.campos[0])), dy = _mm256_sub_ps(py, _mm256_set1_ps(p.campos[1])),
           dz = _mm256_sub_ps(pz, _mm256_set1_ps(p.campos[2]));
    const __m256 inv_len = _mm256_div_ps(one, _mm256_sqrt_ps(Dot3(dx, dy, dz, dx, dy, dz)));
    dx = _mm256_mul_ps(dx, inv_len);
    dy = _mm256_mul_ps(dy, inv_len);
    dz = _mm256_mul_ps(dz, inv_len);
    __m256 basis[16];
    int count = 1;
    basis[0] = _mm256_set1_ps(kShC0);
    if (deg > 0) {
      basis[1] = _mm256_mul_ps(_mm256_set1_ps(-kShC1), dy);
      basis[2] = _mm256_mul_ps(_mm256_set1_ps(kShC1), dz);
      basis[3] = _mm256_mul_ps(_mm256_set1_ps(-kShC1), dx);
      count = 4;
      if (deg > 1) {
        const __m256 x2 = _mm256_mul_ps(dx, dx), y2 = _mm256_mul_ps(dy, dy), z2 = _mm256_mul_ps(dz, dz);
        const __m256 dxy = _mm256_mul_ps(dx, dy), dyz = _mm256_mul_ps(dy, dz), dxz = _mm256_mul_ps(dx, dz);
        basis[4] = _mm256_mul_ps(_mm256_set1_ps(kShC2[0]), dxy);
        basis[5] = _mm256_mul_ps(_mm256_set1_ps(kShC2[1]), dyz);
        basis[6] = _mm256_mul_ps(_mm256_set1_ps(kShC2[2]), _mm256_sub_ps(_mm256_sub_ps(_mm256_mul_ps(two, z2), x2), y2));
        basis[7] = _mm256_mul_ps(_mm256_set1_ps(kShC2[3]), dxz);
        basis[8] = _mm256_mul_ps(_mm256_set1_ps(kShC2[4]), _mm256_sub_ps(x2, y2));
        count = 9;
        if (deg > 2) {
          const __m256 three = _mm256_set1_ps(3.0f), four = _mm256_set1_ps(4.0f);
          basis[9] = _mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(kShC3[0]), dy), _mm256_fmsub_ps(three, x2, y2));
          basis[10] = _mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(kShC3[1]), dxy), dz);
          const __m256 f4 = _mm256_sub_ps(_mm256_sub_ps(_mm256_mul_ps(four, z2), x2), y2);
          basis[11] = _mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(kShC3[2]), dy), f4);
          basis[12] = _mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(kShC3[3]), dz),
                                    _mm256_sub_ps(_mm256_mul_ps(two, z2),
                                                  _mm256_mul_ps(three, _mm256_add_ps(x2, y2))));
          basis[13] = _mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(kShC3[4]), dx), f4);
          basis[14] = _mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(kShC3[5]), dz), _mm256_sub_ps(x2, y2));
          basis[15] = _mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(kShC3[6]), dx), _mm256_fnmadd_ps(three, y2, x2));
          count = 16;
        }
      }
    }
    __m256 cr = zero, cg = zero, cb = zero;
    const float* sh = cloud.sh.data() + i;
    for (int k = 0; k < count; ++k) {
      cr = _mm256_fmadd_ps(basis[k], _mm256_loadu_ps(sh + (size_t(k) * 3 + 0) * n_all), cr);
      cg = _mm256_fmadd_ps(basis[k], _mm256_loadu_ps(sh + (size_t(k) * 3 + 1) * n_all), cg);
      cb = _mm256_fmadd_ps(basis[k], _mm256_loadu_ps(sh + (size_t(k) * 3 + 2) * n_all), cb);
    }
    cr = _mm256_max_ps(_mm256_add_ps(cr, half), zero);
    cg = _mm256_max_ps(_mm256_add_ps(cg, half), zero);
    cb = _mm256_max_ps(_mm256_add_ps(cb, half), zero);
    const __m256 colour_ok = _mm256_and_ps(_mm256_and_ps(Finite(cr), Finite(cg)), Finite(cb));
    bad_mask |= _mm256_movemask_ps(_mm256_andnot_ps(colour_ok, ok));
    ok = _mm256_and_ps(ok, colour_ok);
    bad += __builtin_popcount(bad_mask);
    const int ok_mask = _mm256_movemask_ps(ok);
    _mm256_store_ps(o_u, u);
    _mm256_store_ps(o_v, v);
    _mm256_store_ps(o_a, _mm256_mul_ps(_mm256_set1_ps(-0.5f), _mm256_mul_ps(c, det_inv)));
    _mm256_store_ps(o_b, _mm256_sub_ps(zero, _mm256_mul_ps(b, det_inv)));
    _mm256_store_ps(o_c, _mm256_mul_ps(a, det_inv));
    _mm256_store_ps(o_op, op);
    _mm256_store_ps(o_r, cr);
    _mm256_store_ps(o_g, cg);
    _mm256_store_ps(o_bl, cb);
    _mm256_store_ps(o_level, level);
    _mm256_store_ps(o_z, vz);
    _mm256_store_ps(o_x0, fx0);
    _mm256_store_ps(o_x1, fx1);
    _mm256_store_ps(o_y0, fy0);
    _mm256_store_ps(o_y1, fy1);
    for (int l = 0; l < 8; ++l) {
      if (!(ok_mask >> l & 1)) {
        keys[i + l] = kCulled;
        continue;
      }
      Splat& s = splats[i + l];
      s.u = o_u[l];
      s.v = o_v[l];
      s.pa = o_a[l];
      s.con_b = o_b[l];
      s.con_c = o_c[l];
      s.opacity = o_op[l];
      s.r = o_r[l];
      s.g = o_g[l];
      s.b = o_bl[l];
      s.level = o_level[l];
      s.x0 = int16_t(o_x0[l]);
      s.x1 = int16_t(o_x1[l]);
      s.y0 = int16_t(o_y0[l]);
      s.y1 = int16_t(o_y1[l]);
      keys[i + l] = std::bit_cast<uint32_t>(o_z[l]);
    }
  }
  return bad + PreprocessScalar(p, cloud, vec_end, end, splats, keys);
}

}  // namespace splatcast::render::cpu
