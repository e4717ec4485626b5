// Front-to-back blending, one work group per blend tile and one invocation per pixel, with the
// reference's rules in its order (spec A.5): skip if power > 0; alpha = min(0.99, o e^power);
// skip if alpha < 1/255; stop without blending if T (1 - alpha) < 1e-4; else C += c alpha T.
// Splats are staged through shared memory one per invocation; the group stops when every pixel
// has.
layout(local_size_x = BTILE, local_size_y = BTILE) in;
layout(std430, binding = 0) readonly buffer Ranges { uvec2 ranges[]; };
layout(std430, binding = 1) readonly buffer Vals { uint pair_vals[]; };
layout(std430, binding = 2) readonly buffer Splats { Splat splats[]; };
layout(std430, binding = 3) writeonly buffer Out8 { uint out8[]; };   // RGBA8, alpha = 1 - T
layout(std430, binding = 4) writeonly buffer OutF { vec4 outf[]; };   // RGB linear, T
layout(std430, binding = 5) buffer Counts { uint counts[]; };
uniform ivec2 u_size;
uniform uint u_tiles_x;
uniform vec3 u_background;
uniform int u_outputs;  // bit 0: Out8, bit 1: OutF

#define BATCH (BTILE * BTILE)
shared vec4 s_mean_opacity[BATCH];  // u, v, opacity
shared vec4 s_conic[BATCH];
shared vec4 s_color[BATCH];
shared uvec2 s_box[BATCH];
shared uint s_done;
shared uint s_evals;

uint To8(float x) { return uint(clamp(x, 0.0, 1.0) * 255.0 + 0.5); }

void main() {
  uint tile = gl_WorkGroupID.y * u_tiles_x + gl_WorkGroupID.x;
  ivec2 pix = ivec2(gl_WorkGroupID.xy) * BTILE + ivec2(gl_LocalInvocationID.xy);
  bool inside = pix.x < u_size.x && pix.y < u_size.y;
  bool done = !inside;
  uint t = gl_LocalInvocationIndex;
  uvec2 range = ranges[tile];
  vec2 p = vec2(pix);  // integer pixel coordinates, no +0.5 (reference convention)
  float T = 1.0;
  vec3 C = vec3(0.0);
  uint evals = 0u;
  if (t == 0u) s_evals = 0u;
  for (uint start = range.x; start < range.y; start += uint(BATCH)) {
    if (t == 0u) s_done = 0u;
    GroupSync();
    if (done) atomicAdd(s_done, 1u);
    GroupSync();
    if (s_done == uint(BATCH)) break;  // the same value in every invocation
    uint k = start + t;
    if (k < range.y) {
      Splat s = splats[pair_vals[k]];
      s_mean_opacity[t] = vec4(s.uv, s.conic_opacity.w, 0.0);
      s_box[t] = s.box;
      s_conic[t] = s.conic_opacity;
      s_color[t] = s.color;
    }
    GroupSync();
    uint count = min(uint(BATCH), range.y - start);
    uvec2 up = uvec2(pix);
    for (uint j = 0u; !done && j < count; ++j) {
      // Outside the splat's alpha >= 1/255 box the reference skips the pixel anyway.
      uvec2 box = s_box[j];
      if (up.x < (box.x & 0xffffu) || up.x >= (box.x >> 16) || up.y < (box.y & 0xffffu) ||
          up.y >= (box.y >> 16))
        continue;
      ++evals;
      vec4 mo = s_mean_opacity[j];
      vec4 con = s_conic[j];
      vec2 d = mo.xy - p;  // mean minus pixel
      float power = -0.5 * (con.x * d.x * d.x + con.z * d.y * d.y) - con.y * d.x * d.y;
      if (power > 0.0) continue;
      float alpha = min(0.99, mo.z * exp(power));
      if (alpha < 1.0 / 255.0) continue;
      float next = T * (1.0 - alpha);
      if (next < 1e-4) {
        done = true;
        break;
      }
      C += s_color[j].rgb * (alpha * T);
      T = next;
    }
    GroupSync();  // before the next batch overwrites shared memory
  }
  atomicAdd(s_evals, evals);
  GroupSync();
  if (t == 0u) atomicAdd(counts[COUNT_EVALUATIONS], s_evals);
  if (!inside) return;
  vec3 rgb = C + T * u_background;
  uint o = uint(pix.y) * uint(u_size.x) + uint(pix.x);
  if ((u_outputs & 1) != 0)
    out8[o] = To8(rgb.r) | (To8(rgb.g) << 8) | (To8(rgb.b) << 16) | (To8(1.0 - T) << 24);
  if ((u_outputs & 2) != 0) outf[o] = vec4(rgb, T);
}
