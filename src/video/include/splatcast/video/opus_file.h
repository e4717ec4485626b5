// Ogg/Opus files from Opus packets as they came off the network: muxed by libavformat, never
// re-encoded. One logical stream per speaker; FFmpeg types stay in the .cpp.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <splatcast/core/result.h>

namespace splatcast::video {

// One speaker's packets (48 kHz mono Opus), each with its capture time in microseconds.
struct OpusTrack {
  std::string name;  // written as the stream's title
  struct Packet {
    int64_t capture_us = 0;
    std::vector<uint8_t> data;
  };
  std::vector<Packet> packets;
};

// Writes every track to `path` (.ogg/.opus), all on one clock: the earliest capture time of any
// packet is 0 s, so speakers stay in step. kInvalidArgument for no packets at all, kIo when the
// file cannot be written.
Status WriteOggOpus(const std::string& path, const std::vector<OpusTrack>& tracks);

}  // namespace splatcast::video
