// World-space Gaussians from their faces (reference/gaussianavatars-flame.md §2.3):
// mean = k R x + c, rotation = normalize(q_face * q_local), scale = k s. Reads the avatar's
// local planes (x, y, z, sx, sy, sz, qw, qx, qy, qz) and writes the world planes in that order.
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Local { float local_geom[]; };
layout(std430, binding = 1) readonly buffer Binding { int binding_face[]; };
layout(std430, binding = 2) readonly buffer Frames { float frames[]; };
layout(std430, binding = 3) writeonly buffer World { float world[]; };
uniform uint u_n;

float L(uint plane, uint i) { return local_geom[plane * u_n + i]; }

void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= u_n) return;
  uint o = 17u * uint(binding_face[i]);
  float lx = L(0u, i), ly = L(1u, i), lz = L(2u, i);
  float k = frames[o + 13u];
  world[0u * u_n + i] = k * (frames[o] * lx + frames[o + 1u] * ly + frames[o + 2u] * lz) + frames[o + 14u];
  world[1u * u_n + i] = k * (frames[o + 3u] * lx + frames[o + 4u] * ly + frames[o + 5u] * lz) + frames[o + 15u];
  world[2u * u_n + i] = k * (frames[o + 6u] * lx + frames[o + 7u] * ly + frames[o + 8u] * lz) + frames[o + 16u];
  world[3u * u_n + i] = k * L(3u, i);
  world[4u * u_n + i] = k * L(4u, i);
  world[5u * u_n + i] = k * L(5u, i);
  float aw = frames[o + 9u], ax = frames[o + 10u], ay = frames[o + 11u], az = frames[o + 12u];
  float bw = L(6u, i), bx = L(7u, i), by = L(8u, i), bz = L(9u, i);
  float qw = aw * bw - ax * bx - ay * by - az * bz;
  float qx = aw * bx + ax * bw + ay * bz - az * by;
  float qy = aw * by - ax * bz + ay * bw + az * bx;
  float qz = aw * bz + ax * by - ay * bx + az * bw;
  float inv = 1.0 / sqrt(qw * qw + qx * qx + qy * qy + qz * qz);
  world[6u * u_n + i] = qw * inv;
  world[7u * u_n + i] = qx * inv;
  world[8u * u_n + i] = qy * inv;
  world[9u * u_n + i] = qz * inv;
}
