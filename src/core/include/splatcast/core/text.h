// Text from untrusted peers: names and ids that are echoed to other clients and into logs.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace splatcast::core {

// Whether `s` is well-formed UTF-8 (no overlong forms, surrogates or code points past U+10FFFF).
bool IsValidUtf8(std::string_view s);

// `s` made safe to show: invalid UTF-8 becomes U+FFFD, control characters become spaces, and
// the result is cut to at most `max_bytes` on a character boundary (never inside a character).
std::string SafeText(std::string_view s, size_t max_bytes);

}  // namespace splatcast::core
