// Work-group exclusive prefix sum over 256 invocations (Hillis-Steele in shared memory). Every
// invocation of the group must call it (it has barriers). Returns the exclusive prefix of v;
// *total gets the group's sum.
shared uint s_scan[256];

uint GroupExclusiveScan(uint v, out uint total) {
  uint t = gl_LocalInvocationIndex;
  s_scan[t] = v;
  barrier();
  for (uint off = 1u; off < 256u; off <<= 1) {
    uint add = t >= off ? s_scan[t - off] : 0u;
    barrier();
    s_scan[t] += add;
    barrier();
  }
  uint inclusive = s_scan[t];
  total = s_scan[255];
  barrier();  // s_scan may be reused right after
  return inclusive - v;
}
