// GaussianAvatars face frames of the posed mesh (reference/gaussianavatars-flame.md §2.2), the
// GPU twin of avatar::Avatar::Update: a0 = e1/|e1|, a1 = normalize(a0 x e2), a2 = a0 x a1,
// R = [a0 a1 a2] (columns), k = (|e1| + |a2 . e2|) / 2, centroid; zero-area faces get the
// identity. 17 floats per face: R row-major, quaternion (w, x, y, z), k, centroid.
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Verts { float verts[]; };
layout(std430, binding = 1) readonly buffer Faces { int faces[]; };
layout(std430, binding = 2) writeonly buffer Frames { float frames[]; };
uniform uint u_faces;

vec3 Vertex(int k) { return vec3(verts[3 * k], verts[3 * k + 1], verts[3 * k + 2]); }

void main() {
  uint f = gl_GlobalInvocationID.x;
  if (f >= u_faces) return;
  vec3 v0 = Vertex(faces[3u * f]), v1 = Vertex(faces[3u * f + 1u]), v2 = Vertex(faces[3u * f + 2u]);
  vec3 e1 = v1 - v0, e2 = v2 - v0;
  float sq1 = dot(e1, e1);
  float len1 = sqrt(max(sq1, 1e-20));
  vec3 a0 = e1 / len1;
  vec3 n = cross(a0, e2);
  float nn = dot(n, n);
  vec3 a1 = n / sqrt(max(nn, 1e-20));
  vec3 a2 = cross(a0, a1);
  mat3 r = mat3(a0, a1, a2);  // columns; r[c][row]
  if (sq1 < 1e-20 || nn < 1e-20) r = mat3(1.0);
  float k = 0.5 * (len1 + abs(dot(a2, e2)));
  // Matrix to quaternion, the branch order of Eigen's conversion (used by the CPU binding).
  float m[9] = float[9](r[0][0], r[1][0], r[2][0], r[0][1], r[1][1], r[2][1], r[0][2], r[1][2],
                        r[2][2]);  // row-major
  vec4 q;  // w, x, y, z
  float tr = m[0] + m[4] + m[8];
  if (tr > 0.0) {
    float s = sqrt(tr + 1.0);
    q.x = 0.5 * s;
    s = 0.5 / s;
    q.y = (m[7] - m[5]) * s;
    q.z = (m[2] - m[6]) * s;
    q.w = (m[3] - m[1]) * s;
  } else {
    int i = 0;
    if (m[4] > m[0]) i = 1;
    if (m[8] > m[i * 4]) i = 2;
    int j = (i + 1) % 3, l = (j + 1) % 3;
    float s = sqrt(m[i * 4] - m[j * 4] - m[l * 4] + 1.0);
    float xyz[3];
    xyz[i] = 0.5 * s;
    s = 0.5 / s;
    q.x = (m[l * 3 + j] - m[j * 3 + l]) * s;
    xyz[j] = (m[j * 3 + i] + m[i * 3 + j]) * s;
    xyz[l] = (m[l * 3 + i] + m[i * 3 + l]) * s;
    q.yzw = vec3(xyz[0], xyz[1], xyz[2]);
  }
  vec3 c = (v0 + v1 + v2) / 3.0;
  uint o = 17u * f;
  for (int e = 0; e < 9; ++e) frames[o + uint(e)] = m[e];
  frames[o + 9u] = q.x;
  frames[o + 10u] = q.y;
  frames[o + 11u] = q.z;
  frames[o + 12u] = q.w;
  frames[o + 13u] = k;
  frames[o + 14u] = c.x;
  frames[o + 15u] = c.y;
  frames[o + 16u] = c.z;
}
