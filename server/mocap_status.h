// The MocapStatus a room's participants see: each listener that feeds one of the room's avatars
// with the address and port to type into the phone, packets/s, senders, errors and refusals, and
// what drives each avatar now. Built from the ingest stats of the last Refresh (every second; a
// joiner may see counters up to a second old).
#pragma once

#include <splatcast/ingest/ingest.h>
#include <splatcast/rooms/room_model.h>

#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "config.h"
#include "recordings.h"
#include "splatcast/v1/server.pb.h"

namespace splatcast::server {

class MocapStatusBuilder {
 public:
  // `recordings` (what drives an avatar) must outlive the builder.
  MocapStatusBuilder(const ServerConfig& config, std::vector<std::string> lan_addresses,
                     Recordings* recordings);

  // New ingest counters: packets/s per listener and sender are the change since the last call.
  void Refresh(std::vector<ingest::ListenerStats> stats, int64_t now_us);
  // Thread-safe; takes no other lock than its own (it runs with the room model's lock held).
  v1::MocapStatus Build(const rooms::RoomSnapshot& room, int64_t now_us);

 private:
  struct Rate {
    int64_t t = 0;
    uint64_t n = 0;
    float per_s = 0;
  };
  void UpdateRate(const std::string& key, uint64_t count, int64_t now_us);
  float RateOf(const std::string& key) const;

  const ServerConfig& config_;
  const std::vector<std::string> lan_addresses_;  // this machine's addresses, at start
  Recordings* const recordings_;
  std::mutex mutex_;  // rates_, stats_
  std::map<std::string, Rate> rates_;
  std::vector<ingest::ListenerStats> stats_;
};

}  // namespace splatcast::server
