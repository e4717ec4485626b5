// A token bucket on a caller-supplied clock (microseconds), so rate limits are tested without
// sleeping: client messages per session (rooms), datagrams per mocap sender (ingest).
#pragma once

#include <cstdint>

namespace splatcast::core {

class TokenBucket {
 public:
  TokenBucket() = default;  // no tokens until given a rate
  // Starts full: `burst` tokens, refilled at `per_s` up to `burst`.
  TokenBucket(double per_s, double burst, int64_t now_us = 0)
      : per_s_(per_s), burst_(burst), tokens_(burst), last_us_(now_us) {}
  // Spends one token if there is one.
  bool Take(int64_t now_us);
  bool Empty(int64_t now_us);
  // Microseconds until a token is available (0 = now).
  int64_t WaitUs(int64_t now_us);

 private:
  void Refill(int64_t now_us);
  double per_s_ = 1, burst_ = 0, tokens_ = 0;
  int64_t last_us_ = 0;
};

}  // namespace splatcast::core
