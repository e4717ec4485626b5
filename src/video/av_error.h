// FFmpeg's message for an error code (private to the video module).
#pragma once

extern "C" {
#include <libavutil/error.h>
}

#include <string>

namespace splatcast::video {

inline std::string AvError(int code) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {};
  av_strerror(code, buf, sizeof(buf));
  return buf;
}

}  // namespace splatcast::video
