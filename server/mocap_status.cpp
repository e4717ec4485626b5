#include "mocap_status.h"

#include <splatcast/core/text.h>

#include <algorithm>
#include <set>

#include "phone_setup.h"

namespace splatcast::server {
namespace {

std::string SenderKey(const std::string& listener, const std::string& address,
                      const std::string& avatar) {
  return listener + '\n' + address + '\n' + avatar;
}

}  // namespace

MocapStatusBuilder::MocapStatusBuilder(const ServerConfig& config,
                                       std::vector<std::string> lan_addresses,
                                       Recordings* recordings)
    : config_(config), lan_addresses_(std::move(lan_addresses)), recordings_(recordings) {}

void MocapStatusBuilder::Refresh(std::vector<ingest::ListenerStats> stats, int64_t now_us) {
  std::lock_guard lock(mutex_);
  for (const auto& l : stats) {
    UpdateRate(l.name, l.datagrams, now_us);
    for (const auto& snd : l.senders)
      UpdateRate(SenderKey(l.name, snd.address, snd.avatar), snd.datagrams, now_us);
  }
  stats_ = std::move(stats);
}

// Caller holds mutex_.
void MocapStatusBuilder::UpdateRate(const std::string& key, uint64_t count, int64_t now_us) {
  auto& r = rates_[key];
  if (r.t != 0 && now_us > r.t)
    r.per_s = float(double(count - std::min(count, r.n)) * 1e6 / double(now_us - r.t));
  r.t = now_us;
  r.n = count;
}

// Caller holds mutex_.
float MocapStatusBuilder::RateOf(const std::string& key) const {
  auto it = rates_.find(key);
  return it == rates_.end() ? 0.f : it->second.per_s;
}

v1::MocapStatus MocapStatusBuilder::Build(const rooms::RoomSnapshot& room, int64_t now_us) {
  v1::MocapStatus out;
  std::set<std::string> in_room;
  for (const auto& a : room.avatars) in_room.insert(a.id);
  auto ago_ms = [now_us](int64_t t) {
    return t > 0 ? std::max<int64_t>(0, (now_us - t) / 1000) : int64_t{-1};
  };
  std::lock_guard lock(mutex_);
  for (const auto& l : stats_) {
    auto cfg = std::find_if(config_.listeners.begin(), config_.listeners.end(),
                            [&](const auto& c) { return c.name == l.name; });
    if (cfg == config_.listeners.end()) continue;
    bool relevant = in_room.count(l.avatar) > 0;
    for (const auto& b : l.bound_avatars) relevant = relevant || in_room.count(b) > 0;
    for (const auto& snd : l.senders) relevant = relevant || in_room.count(snd.avatar) > 0;
    if (!relevant) continue;
    auto* x = out.add_listeners();
    x->set_name(l.name);
    x->set_protocol(cfg->protocol);
    x->set_port(l.port);
    for (const auto& h : PhoneHosts(config_, *cfg, lan_addresses_)) x->add_hosts(h);
    x->set_avatar_id(l.avatar);
    for (const auto& b : l.bound_avatars) x->add_bound_avatar_ids(b);
    x->set_open_to_anyone(cfg->allowed_senders.empty());
    x->set_packets_per_s(RateOf(l.name));
    x->set_datagrams(l.datagrams);
    x->set_parse_errors(l.parse_errors);
    x->set_unknown_senders(l.unknown_senders);
    x->set_rate_limited(l.rate_limited);
    x->set_last_refused_sender(l.last_refused_sender);
    x->set_last_refused_ms_ago(ago_ms(l.last_refused_us));
    x->set_last_error(core::SafeText(l.last_error, 200));
    for (const auto& snd : l.senders) {
      auto* y = x->add_senders();
      y->set_address(snd.address);
      y->set_avatar_id(snd.avatar);
      y->set_packets_per_s(RateOf(SenderKey(l.name, snd.address, snd.avatar)));
      y->set_datagrams(snd.datagrams);
      y->set_frames(snd.frames);
      y->set_last_seen_ms_ago(ago_ms(snd.last_seen_us));
    }
  }
  for (const auto& a : room.avatars) {
    auto* d = out.add_avatars();
    d->set_avatar_id(a.id);
    d->set_last_phone_frame_ms_ago(ago_ms(recordings_->LastPhoneFrameUs(a.id)));
    using D = v1::AvatarDriver;
    D::Driver driver = D::DRIVER_NONE;
    if (a.manual_holder.id != 0) {
      driver = D::DRIVER_MANUAL;
    } else {
      switch (recordings_->DriverOf(a.id, now_us)) {
        case Recordings::Driver::kPhone:
          driver = D::DRIVER_PHONE;
          break;
        case Recordings::Driver::kReplay:
          driver = D::DRIVER_REPLAY;
          break;
        case Recordings::Driver::kIdle:
          driver = D::DRIVER_IDLE_ANIMATION;
          break;
        case Recordings::Driver::kNone:
          break;
      }
    }
    d->set_driver(driver);
  }
  return out;
}

}  // namespace splatcast::server
