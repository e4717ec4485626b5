// Work-group exclusive prefix sum over 256 invocations. Every invocation of the group must
// call it (it has barriers). Returns the exclusive prefix of v; *total gets the group's sum.
// With SUBGROUP_SCAN (GL_KHR_shader_subgroup_arithmetic, subgroups of 16 or more) a subgroup
// scan plus one shared-memory step over the subgroup sums; otherwise a two-level scan in shared
// memory, the only path on llvmpipe.
#if defined(SUBGROUP_SCAN)
shared uint s_subgroup_sums[64];

uint GroupExclusiveScan(uint v, out uint total) {
  uint exclusive = subgroupExclusiveAdd(v);
  if (gl_SubgroupInvocationID == gl_SubgroupSize - 1u) s_subgroup_sums[gl_SubgroupID] = exclusive + v;
  GroupSync();
  if (gl_SubgroupID == 0u) {
    bool lane = gl_SubgroupInvocationID < gl_NumSubgroups;
    uint w = lane ? s_subgroup_sums[gl_SubgroupInvocationID] : 0u;
    uint before = subgroupExclusiveAdd(w);
    uint all_sum = subgroupAdd(w);
    if (lane) s_subgroup_sums[gl_SubgroupInvocationID] = before;
    if (gl_SubgroupInvocationID == 0u) s_subgroup_sums[63] = all_sum;
  }
  GroupSync();
  total = s_subgroup_sums[63];
  uint result = exclusive + s_subgroup_sums[gl_SubgroupID];
  GroupSync();  // s_subgroup_sums may be reused right after
  return result;
}
#else
// Two levels over a 16 x 16 layout: 16 invocations scan a row each, one scans the row sums.
// Four barriers instead of the 16 of a Hillis-Steele scan; barriers are what costs on
// llvmpipe (coroutine switches), and on GPUs the short serial loops are as fast.
shared uint s_scan[256];
shared uint s_rows[17];  // exclusive row offsets, then the total

uint GroupExclusiveScan(uint v, out uint total) {
  uint t = gl_LocalInvocationIndex;
  s_scan[t] = v;
  GroupSync();
  if (t < 16u) {
    uint sum = 0u;
    for (uint k = 0u; k < 16u; ++k) {
      uint x = s_scan[t * 16u + k];
      s_scan[t * 16u + k] = sum;
      sum += x;
    }
    s_rows[t] = sum;
  }
  GroupSync();
  if (t == 0u) {
    uint sum = 0u;
    for (uint k = 0u; k < 16u; ++k) {
      uint x = s_rows[k];
      s_rows[k] = sum;
      sum += x;
    }
    s_rows[16] = sum;
  }
  GroupSync();
  uint result = s_scan[t] + s_rows[t / 16u];
  total = s_rows[16];
  GroupSync();  // s_scan and s_rows may be reused right after
  return result;
}
#endif
