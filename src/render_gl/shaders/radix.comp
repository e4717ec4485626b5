// One pass of a stable LSD radix sort on 4-bit digits in plain compute (no subgroups): per block
// of 2048 keys a digit histogram (RADIX_HIST), an exclusive scan of the [digit][block] table
// (scan.comp SCAN_SINGLE), then the stable scatter (RADIX_SCATTER). Each invocation owns 8
// consecutive keys; ranks inside a block come from a [digit][invocation] count table in shared
// memory, scanned in that order, so equal digits keep their input order.
layout(local_size_x = 256) in;
#define ITEMS 8u
#define BLOCK 2048u
#define DIGITS 16u

layout(std430, binding = 0) readonly buffer KeysIn { uint keys_in[]; };
layout(std430, binding = 1) readonly buffer ValsIn { uint vals_in[]; };
layout(std430, binding = 2) writeonly buffer KeysOut { uint keys_out[]; };
layout(std430, binding = 3) writeonly buffer ValsOut { uint vals_out[]; };
layout(std430, binding = 4) buffer Hist { uint hist[]; };  // [digit][block]
layout(std430, binding = 5) buffer Counts { uint counts[]; };
uniform uint u_shift;
uniform int u_count_slot;
uniform uint u_cap;

uint ElementCount() { return min(counts[u_count_slot], u_cap); }
uint Digit(uint key) { return (key >> u_shift) & (DIGITS - 1u); }

// Eight 4-bit counters per word: at most ITEMS = 8 keys per invocation, so no counter overflows.
void CountDigits(uint base, uint n, out uvec2 packed_counts) {
  packed_counts = uvec2(0u);
  for (uint j = 0u; j < ITEMS; ++j) {
    if (base + j >= n) break;
    uint d = Digit(keys_in[base + j]);
    if (d < 8u) packed_counts.x += 1u << (4u * d); else packed_counts.y += 1u << (4u * (d - 8u));
  }
}
uint Count(uvec2 c, uint d) { return ((d < 8u ? c.x : c.y) >> (4u * (d & 7u))) & 15u; }

#if defined(RADIX_HIST)
shared uint s_hist[DIGITS];

void main() {
  uint n = ElementCount();
  uint blocks = (n + BLOCK - 1u) / BLOCK;
  uint block = gl_WorkGroupID.x;
  if (block >= blocks) return;  // the whole group leaves together
  uint t = gl_LocalInvocationIndex;
  if (t < DIGITS) s_hist[t] = 0u;
  GroupSync();
  uvec2 c;
  CountDigits(block * BLOCK + t * ITEMS, n, c);
  for (uint d = 0u; d < DIGITS; ++d) {
    uint k = Count(c, d);
    if (k != 0u) atomicAdd(s_hist[d], k);
  }
  GroupSync();
  if (t < DIGITS) hist[t * blocks + block] = s_hist[t];
}

#elif defined(RADIX_SCATTER)
shared uint s_rank[DIGITS * 256u];  // [digit][invocation], 16 KiB
shared uint s_digit_start[DIGITS];  // keys of smaller digits in this block

void main() {
  uint n = ElementCount();
  uint blocks = (n + BLOCK - 1u) / BLOCK;
  uint block = gl_WorkGroupID.x;
  if (block >= blocks) return;
  uint t = gl_LocalInvocationIndex;
  uint base = block * BLOCK + t * ITEMS;
  uvec2 c;
  CountDigits(base, n, c);
  for (uint d = 0u; d < DIGITS; ++d) s_rank[d * 256u + t] = Count(c, d);
  GroupSync();
  // Exclusive scan of the table in [digit][invocation] order; invocation t scans entries
  // [16 t, 16 t + 16) and the group scan adds what comes before.
  uint run = 0u;
  for (uint e = 0u; e < DIGITS; ++e) {
    uint x = s_rank[t * DIGITS + e];
    s_rank[t * DIGITS + e] = run;
    run += x;
  }
  uint total;
  uint before = GroupExclusiveScan(run, total);
  for (uint e = 0u; e < DIGITS; ++e) s_rank[t * DIGITS + e] += before;
  GroupSync();
  // The global table already counts the smaller digits of every block: keep only the rank
  // among this block's keys of the same digit.
  if (t < DIGITS) s_digit_start[t] = s_rank[t * 256u];
  GroupSync();
  for (uint j = 0u; j < ITEMS; ++j) {
    uint i = base + j;
    if (i >= n) break;
    uint key = keys_in[i];
    uint d = Digit(key);
    uint slot = d * 256u + t;  // only invocation t touches its slots from here on
    uint pos = hist[d * blocks + block] + s_rank[slot] - s_digit_start[d];
    s_rank[slot] += 1u;
    keys_out[pos] = key;
    vals_out[pos] = vals_in[i];
  }
}
#endif
