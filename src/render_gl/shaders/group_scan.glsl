// Work-group exclusive prefix sum over 256 invocations. Every invocation of the group must
// call it (it has barriers). Returns the exclusive prefix of v; *total gets the group's sum.
// With SUBGROUP_SCAN (GL_KHR_shader_subgroup_arithmetic, subgroups of 16 or more) a subgroup
// scan plus one shared-memory step over the subgroup sums; otherwise Hillis-Steele in shared
// memory (8 steps), the only path on llvmpipe.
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
shared uint s_scan[256];

uint GroupExclusiveScan(uint v, out uint total) {
  uint t = gl_LocalInvocationIndex;
  s_scan[t] = v;
  GroupSync();
  for (uint off = 1u; off < 256u; off <<= 1) {
    uint add = t >= off ? s_scan[t - off] : 0u;
    GroupSync();
    s_scan[t] += add;
    GroupSync();
  }
  uint inclusive = s_scan[t];
  total = s_scan[255];
  GroupSync();  // s_scan may be reused right after
  return inclusive - v;
}
#endif
