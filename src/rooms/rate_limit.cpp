#include <splatcast/rooms/rate_limit.h>

#include <algorithm>
#include <cmath>

namespace splatcast::rooms {

// A token refilled in pieces can add up to a hair under 1.0.
constexpr double kOne = 1.0 - 1e-9;

Status RateLimit::Validate(const std::string& name) const {
  if (!std::isfinite(per_s) || !std::isfinite(burst) || per_s <= 0 || burst < 1) {
    return Unexpected(ErrorCode::kInvalidArgument, name + ": need per_s > 0 and burst >= 1");
  }
  return Ok();
}

void TokenBucket::Refill(int64_t now_us) {
  if (now_us > last_us_) {
    tokens_ = std::min(limit_.burst, tokens_ + double(now_us - last_us_) * 1e-6 * limit_.per_s);
    last_us_ = now_us;
  }
}

bool TokenBucket::Take(int64_t now_us) {
  Refill(now_us);
  if (tokens_ < kOne) return false;
  tokens_ -= 1.0;
  return true;
}

bool TokenBucket::Empty(int64_t now_us) {
  Refill(now_us);
  return tokens_ < kOne;
}

}  // namespace splatcast::rooms
