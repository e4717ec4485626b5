#include <splatcast/rooms/rate_limit.h>

#include <cmath>

namespace splatcast::rooms {

Status RateLimit::Validate(const std::string& name) const {
  if (!std::isfinite(per_s) || !std::isfinite(burst) || per_s <= 0 || burst < 1) {
    return Unexpected(ErrorCode::kInvalidArgument, name + ": need per_s > 0 and burst >= 1");
  }
  return Ok();
}

}  // namespace splatcast::rooms
