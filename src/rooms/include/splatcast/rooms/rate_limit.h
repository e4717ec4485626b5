// Token buckets on an injected clock (microseconds), so limits are tested without sleeping.
#pragma once

#include <splatcast/core/result.h>

#include <cstdint>
#include <string>

namespace splatcast::rooms {

struct RateLimit {
  double per_s = 10;  // sustained rate
  double burst = 20;  // tokens a quiet client may spend at once
  Status Validate(const std::string& name) const;
};

class TokenBucket {
 public:
  TokenBucket() = default;
  TokenBucket(RateLimit limit, int64_t now_us)
      : limit_(limit), tokens_(limit.burst), last_us_(now_us) {}
  // Spends one token if there is one.
  bool Take(int64_t now_us);
  bool Empty(int64_t now_us);

 private:
  void Refill(int64_t now_us);
  RateLimit limit_;
  double tokens_ = 0;
  int64_t last_us_ = 0;
};

}  // namespace splatcast::rooms
