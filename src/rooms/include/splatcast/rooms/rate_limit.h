// A per-session rate limit: the rate and burst of a core::TokenBucket, as configured.
#pragma once

#include <splatcast/core/result.h>
#include <splatcast/core/token_bucket.h>

#include <cstdint>
#include <string>

namespace splatcast::rooms {

struct RateLimit {
  double per_s = 10;  // sustained rate
  double burst = 20;  // tokens a quiet client may spend at once
  // "`name`: need per_s > 0 and burst >= 1" when unusable.
  Status Validate(const std::string& name) const;
  core::TokenBucket Bucket(int64_t now_us) const { return {per_s, burst, now_us}; }
};

}  // namespace splatcast::rooms
