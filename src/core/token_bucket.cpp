#include <splatcast/core/token_bucket.h>

#include <algorithm>
#include <limits>

namespace splatcast::core {

// A token refilled in pieces can add up to a hair under 1.0.
constexpr double kOne = 1.0 - 1e-9;

void TokenBucket::Refill(int64_t now_us) {
  if (now_us > last_us_) {
    tokens_ = std::min(burst_, tokens_ + double(now_us - last_us_) * 1e-6 * per_s_);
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

int64_t TokenBucket::WaitUs(int64_t now_us) {
  Refill(now_us);
  if (tokens_ >= kOne) return 0;
  return per_s_ > 0 ? int64_t((1.0 - tokens_) / per_s_ * 1e6) + 1
                    : std::numeric_limits<int64_t>::max();
}

}  // namespace splatcast::core
