// Per-Gaussian preprocessing, the GPU twin of src/render/preprocess.cpp (reference spec A.3):
// near cull, 3D covariance, EWA projection with the 1.3 tan clamp, +0.3 dilation, conic,
// 3-sigma tile rectangle trimmed to the box where alpha can reach 1/255, SH colour.
layout(local_size_x = 256) in;

layout(std430, binding = 0) readonly buffer Geom { float geom[]; };  // 10 planes of N: pos, scale, rot
layout(std430, binding = 1) readonly buffer Attr { float attr[]; };  // opacity, then 3K SH planes
layout(std430, binding = 2) writeonly buffer Splats { Splat splats[]; };
layout(std430, binding = 3) writeonly buffer Depth { uint depth_bits[]; };
layout(std430, binding = 4) writeonly buffer Touched { uint touched[]; };
layout(std430, binding = 5) buffer Counts { uint counts[]; };

uniform uint u_n;
uniform int u_sh_degree;
uniform float u_w[9];  // world-to-camera rotation, row-major
uniform vec3 u_t;      // world-to-camera translation
uniform vec3 u_campos;
uniform vec2 u_focal;
uniform vec2 u_offset;  // cx - 0.5, cy - 0.5
uniform vec2 u_lim;     // 1.3 tan(fov / 2)
uniform vec2 u_grid;    // tiles per row / column
uniform ivec2 u_size;
uniform float u_modifier;

const float kShC0 = 0.28209479177387814;
const float kShC1 = 0.4886025119029199;
const float kShC2[5] = float[5](1.0925484305920792, -1.0925484305920792, 0.31539156525252005,
                                -1.0925484305920792, 0.5462742152960396);
const float kShC3[7] = float[7](-0.5900435899266435, 2.890611442640554, -0.4570457994644658,
                                0.3731763325901154, -0.4570457994644658, 1.445305721320277,
                                -0.5900435899266435);

float G(uint plane, uint i) { return geom[plane * u_n + i]; }
vec3 Sh(uint i, int k) {
  uint base = uint(1 + 3 * k);
  return vec3(attr[base * u_n + i], attr[(base + 1u) * u_n + i], attr[(base + 2u) * u_n + i]);
}

vec3 ShColor(uint i, vec3 d) {
  float x = d.x, y = d.y, z = d.z;
  vec3 c = kShC0 * Sh(i, 0);
  if (u_sh_degree > 0) {
    c += -kShC1 * y * Sh(i, 1) + kShC1 * z * Sh(i, 2) - kShC1 * x * Sh(i, 3);
    if (u_sh_degree > 1) {
      float xx = x * x, yy = y * y, zz = z * z, xy = x * y, yz = y * z, xz = x * z;
      c += kShC2[0] * xy * Sh(i, 4) + kShC2[1] * yz * Sh(i, 5) +
           kShC2[2] * (2.0 * zz - xx - yy) * Sh(i, 6) + kShC2[3] * xz * Sh(i, 7) +
           kShC2[4] * (xx - yy) * Sh(i, 8);
      if (u_sh_degree > 2) {
        c += kShC3[0] * y * (3.0 * xx - yy) * Sh(i, 9) + kShC3[1] * xy * z * Sh(i, 10) +
             kShC3[2] * y * (4.0 * zz - xx - yy) * Sh(i, 11) +
             kShC3[3] * z * (2.0 * zz - 3.0 * xx - 3.0 * yy) * Sh(i, 12) +
             kShC3[4] * x * (4.0 * zz - xx - yy) * Sh(i, 13) +
             kShC3[5] * z * (xx - yy) * Sh(i, 14) + kShC3[6] * x * (xx - 3.0 * yy) * Sh(i, 15);
      }
    }
  }
  return max(c + 0.5, vec3(0.0));
}

void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= u_n) return;
  touched[i] = 0u;
  depth_bits[i] = 0xffffffffu;
  float px = G(0u, i), py = G(1u, i), pz = G(2u, i);
  float vx = u_w[0] * px + u_w[1] * py + u_w[2] * pz + u_t.x;
  float vy = u_w[3] * px + u_w[4] * py + u_w[5] * pz + u_t.y;
  float vz = u_w[6] * px + u_w[7] * py + u_w[8] * pz + u_t.z;
  float sx = u_modifier * G(3u, i), sy = u_modifier * G(4u, i), sz = u_modifier * G(5u, i);
  float qr = G(6u, i), qx = G(7u, i), qy = G(8u, i), qz = G(9u, i);
  float op = attr[i];
  if (!(Finite(vx) && Finite(vy) && Finite(vz) && Finite(sx) && Finite(sy) && Finite(sz) &&
        Finite(qr) && Finite(qx) && Finite(qy) && Finite(qz) && Finite(op))) {
    atomicAdd(counts[COUNT_NON_FINITE], 1u);
    return;
  }
  // 1. Near cull; opacities below 1/255 can never reach alpha 1/255.
  if (!(vz > 0.2)) return;
  if (!(op >= 1.0 / 255.0)) return;
  // 2. 3D covariance R S S^T R^T.
  float r00 = 1.0 - 2.0 * (qy * qy + qz * qz), r01 = 2.0 * (qx * qy - qr * qz),
        r02 = 2.0 * (qx * qz + qr * qy);
  float r10 = 2.0 * (qx * qy + qr * qz), r11 = 1.0 - 2.0 * (qx * qx + qz * qz),
        r12 = 2.0 * (qy * qz - qr * qx);
  float r20 = 2.0 * (qx * qz - qr * qy), r21 = 2.0 * (qy * qz + qr * qx),
        r22 = 1.0 - 2.0 * (qx * qx + qy * qy);
  float m00 = r00 * sx, m01 = r01 * sy, m02 = r02 * sz;
  float m10 = r10 * sx, m11 = r11 * sy, m12 = r12 * sz;
  float m20 = r20 * sx, m21 = r21 * sy, m22 = r22 * sz;
  float s00 = m00 * m00 + m01 * m01 + m02 * m02;
  float s01 = m00 * m10 + m01 * m11 + m02 * m12;
  float s02 = m00 * m20 + m01 * m21 + m02 * m22;
  float s11 = m10 * m10 + m11 * m11 + m12 * m12;
  float s12 = m10 * m20 + m11 * m21 + m12 * m22;
  float s22 = m20 * m20 + m21 * m21 + m22 * m22;
  // 3. EWA: Jacobian at the mean with x/z, y/z clamped to 1.3 tan(fov/2).
  float fx = u_focal.x, fy = u_focal.y;
  float txz = clamp(vx / vz, -u_lim.x, u_lim.x) * vz;
  float tyz = clamp(vy / vz, -u_lim.y, u_lim.y) * vz;
  float j00 = fx / vz, j02 = -fx * txz / (vz * vz);
  float j11 = fy / vz, j12 = -fy * tyz / (vz * vz);
  float t00 = j00 * u_w[0] + j02 * u_w[6], t01 = j00 * u_w[1] + j02 * u_w[7],
        t02 = j00 * u_w[2] + j02 * u_w[8];
  float t10 = j11 * u_w[3] + j12 * u_w[6], t11 = j11 * u_w[4] + j12 * u_w[7],
        t12 = j11 * u_w[5] + j12 * u_w[8];
  float q0 = t00 * s00 + t01 * s01 + t02 * s02;
  float q1 = t00 * s01 + t01 * s11 + t02 * s12;
  float q2 = t00 * s02 + t01 * s12 + t02 * s22;
  float p0 = t10 * s00 + t11 * s01 + t12 * s02;
  float p1 = t10 * s01 + t11 * s11 + t12 * s12;
  float p2 = t10 * s02 + t11 * s12 + t12 * s22;
  // 4. Low-pass dilation.
  float a = q0 * t00 + q1 * t01 + q2 * t02 + 0.3;
  float b = q0 * t10 + q1 * t11 + q2 * t12;
  float c = p0 * t10 + p1 * t11 + p2 * t12 + 0.3;
  // 5. Inverse.
  float det = a * c - b * b;
  if (det == 0.0 || !Finite(det)) return;
  float det_inv = 1.0 / det;
  // 6. Radius from the larger eigenvalue, discriminant floored at 0.1.
  float mid = 0.5 * (a + c);
  float lambda1 = mid + sqrt(max(0.1, mid * mid - det));
  float radius = ceil(3.0 * sqrt(lambda1));
  // 7. Pixel mean.
  float u = fx * vx / vz + u_offset.x;
  float v = fy * vy / vz + u_offset.y;
  if (!Finite(u) || !Finite(v) || !Finite(radius)) return;
  // 8. Tile rectangle, clamped in float before the conversion so that nothing overflows.
  float tile = float(TILE);
  int rx0 = int(clamp((u - radius) / tile, 0.0, u_grid.x));
  int rx1 = int(clamp((u + radius + tile - 1.0) / tile, 0.0, u_grid.x));
  int ry0 = int(clamp((v - radius) / tile, 0.0, u_grid.y));
  int ry1 = int(clamp((v + radius + tile - 1.0) / tile, 0.0, u_grid.y));
  if (rx0 >= rx1 || ry0 >= ry1) return;
  // Exact-output trim, as the CPU renderer: outside the box of {alpha >= 1/255} every pixel is
  // skipped anyway (margin 0.1 % + 1 px for rounding).
  float level = 2.0 * log(255.0 * op);
  float hx = sqrt(max(0.0, level * a)) * 1.001 + 1.0;
  float hy = sqrt(max(0.0, level * c)) * 1.001 + 1.0;
  float fx0 = max(ceil(u - hx), float(rx0 * TILE));
  float fx1 = min(floor(u + hx) + 1.0, float(min(rx1 * TILE, u_size.x)));
  float fy0 = max(ceil(v - hy), float(ry0 * TILE));
  float fy1 = min(floor(v + hy) + 1.0, float(min(ry1 * TILE, u_size.y)));
  if (!(fx0 < fx1 && fy0 < fy1)) return;
  // 9. Colour from SH along the world-space viewing direction.
  vec3 dir = vec3(px, py, pz) - u_campos;
  dir *= 1.0 / sqrt(dot(dir, dir));
  vec3 rgb = ShColor(i, dir);
  if (!(Finite(rgb.r) && Finite(rgb.g) && Finite(rgb.b))) {
    atomicAdd(counts[COUNT_NON_FINITE], 1u);
    return;
  }
  int tx0 = int(fx0) / BTILE, tx1 = (int(fx1) - 1) / BTILE + 1;
  int ty0 = int(fy0) / BTILE, ty1 = (int(fy1) - 1) / BTILE + 1;
  uvec2 box = uvec2(uint(fx0) | (uint(fx1) << 16), uint(fy0) | (uint(fy1) << 16));
  vec3 conic = vec3(c * det_inv, -b * det_inv, a * det_inv);
  // Tiles of the box that the alpha >= 1/255 ellipse really meets; the emit pass repeats the
  // test. level is stored with the CPU renderer's 0.2 % margin.
  float tile_level = level * 1.002;
  uint count = 0u;
  for (int ty = ty0; ty < ty1; ++ty)
    for (int tx = tx0; tx < tx1; ++tx) count += EllipseMeetsTile(vec2(u, v), conic, tile_level, tx, ty) ? 1u : 0u;
  if (count == 0u) return;
  splats[i] = Splat(vec2(u, v), box, vec4(conic, op), vec4(rgb, tile_level), ivec4(tx0, ty0, tx1, ty1));
  depth_bits[i] = floatBitsToUint(vz);  // positive floats order like their bits
  touched[i] = count;
}
