#include <splatcast/auth/token.h>
#include <splatcast/core/check.h>
#include <splatcast/core/log.h>
#include <splatcast/core/text.h>
#include <splatcast/rooms/room_model.h>

#include <algorithm>
#include <cmath>
#include <set>

namespace splatcast::rooms {

const char* ToString(MessageKind kind) {
  switch (kind) {
    case MessageKind::kState:
      return "state";
    case MessageKind::kManual:
      return "manual";
    case MessageKind::kKeyframe:
      return "keyframe";
    case MessageKind::kPing:
      return "ping";
    case MessageKind::kOther:
      return "other";
    case MessageKind::kAudio:
      return "audio";
  }
  return "other";
}

const RateLimit& Limits::Of(MessageKind kind) const {
  switch (kind) {
    case MessageKind::kState:
      return state;
    case MessageKind::kManual:
      return manual;
    case MessageKind::kKeyframe:
      return keyframe;
    case MessageKind::kPing:
      return ping;
    case MessageKind::kAudio:
      return audio;
    case MessageKind::kOther:
      break;
  }
  return messages;
}

Status Limits::Validate() const {
  for (auto [limit, name] : {std::pair{&messages, "messages"},
                             {&state, "state"},
                             {&manual, "manual"},
                             {&keyframe, "keyframe"},
                             {&ping, "ping"},
                             {&audio, "audio"},
                             {&abuse, "abuse"}}) {
    SPLATCAST_RETURN_IF_ERROR(limit->Validate(std::string("rate limit '") + name + "'"));
  }
  if (join_timeout_us <= 0)
    return Unexpected(ErrorCode::kInvalidArgument, "join timeout must be > 0");
  if (room_state_interval_us < 0)
    return Unexpected(ErrorCode::kInvalidArgument, "room state interval must be >= 0");
  if (max_name_bytes < 4)
    return Unexpected(ErrorCode::kInvalidArgument, "names need at least 4 bytes");
  return Ok();
}

struct RoomModel::Avatar {
  AvatarDef def;
  std::string room;
  Camera camera;
  bool mocap_live = false;
  bool recording = false;
  SessionId holder = 0;
};

struct RoomModel::Room {
  std::string id;
  std::vector<Avatar*> avatars;
  std::map<SessionId, std::string> viewers;  // id -> name
  bool voice = true;
  // Coalescing: one pending change (or several: kChanged) waits for the next slot.
  bool dirty = false;
  int pending = 0;
  RoomEvent pending_event = RoomEvent::kChanged;
  ViewerRef pending_viewer;
  SessionId pending_except = 0;  // the joiner, who already has its own snapshot
  int64_t last_broadcast_us = INT64_MIN / 2;
};

struct RoomModel::Stream {
  StreamDef def;
  Avatar* avatar = nullptr;
  std::vector<SessionId> subscribers;
};

struct RoomModel::Session {
  SessionId id = 0;
  std::string peer;
  std::string room;  // "" = not joined
  std::string name;
  std::string admin_token;  // as presented at join, to re-check when the token changes
  std::set<uint32_t> subscriptions;
  int64_t unjoined_since_us = 0;
  int protocol_errors = 0;
  int bad_tokens = 0;
  uint32_t last_ack = 0;
  bool muted = false;
  int64_t last_audio_error_us = INT64_MIN / 2;
  int64_t rtt_us = 0;
  bool closing = false;  // asked the transport to close it; ignore what still arrives
  core::TokenBucket messages, kinds[kNumMessageKinds], abuse;
  int64_t last_rate_error_us = INT64_MIN / 2;
};

RoomModel::RoomModel(Limits limits, std::vector<RoomDef> rooms, RoomEvents* events)
    : limits_(std::move(limits)), events_(events) {
  SPLATCAST_CHECK(limits_.Validate());  // the configuration checked them, naming its keys
  for (auto& rd : rooms) {
    auto room = std::make_unique<Room>();
    room->id = rd.id;
    room->voice = rd.voice;
    for (auto& ad : rd.avatars) {
      auto owned = std::make_unique<Avatar>(Avatar{ad, rd.id, ad.camera});
      Avatar* a = owned.get();
      room->avatars.push_back(a);
      avatars_[ad.id] = std::move(owned);
      for (const auto& sd : ad.streams) streams_[sd.id] = Stream{sd, a, {}};
    }
    rooms_[rd.id] = std::move(room);
  }
}

RoomModel::~RoomModel() = default;

// ------------------------------------------------------------------ connections

RoomModel::Session* RoomModel::FindLocked(SessionId id) {
  auto it = sessions_.find(id);
  return it == sessions_.end() || it->second->closing ? nullptr : it->second.get();
}

void RoomModel::Open(SessionId id, const std::string& peer, int64_t now_us) {
  std::lock_guard lock(mutex_);
  auto s = std::make_unique<Session>();
  s->id = id;
  s->peer = peer;
  s->unjoined_since_us = now_us;
  s->messages = limits_.messages.Bucket(now_us);
  for (int k = 0; k < kNumMessageKinds; ++k) {
    s->kinds[k] = limits_.Of(MessageKind(k)).Bucket(now_us);
  }
  s->abuse = limits_.abuse.Bucket(now_us);
  sessions_[id] = std::move(s);
}

void RoomModel::Close(SessionId id, int64_t now_us) {
  std::lock_guard lock(mutex_);
  auto it = sessions_.find(id);
  if (it == sessions_.end()) return;
  LeaveLocked(*it->second, now_us);
  sessions_.erase(it);
}

bool RoomModel::Admit(SessionId id, MessageKind kind, uint32_t request_id, int64_t now_us) {
  std::lock_guard lock(mutex_);
  Session* s = FindLocked(id);
  if (!s) return false;
  const int k = int(kind);
  if (s->messages.Take(now_us) && (kind == MessageKind::kOther || s->kinds[k].Take(now_us)))
    return true;
  ++counters_.rate_limited[k];
  if (!s->abuse.Take(now_us)) {
    ++counters_.closed_rate_limit;
    s->closing = true;
    events_->SendError(id, request_id, Refusal::kRateLimited,
                       "rate limit exceeded persistently: closing");
    events_->CloseSession(id, 1008, "rate limit exceeded");
    return false;
  }
  if (now_us - s->last_rate_error_us >= 1'000'000) {  // tell once a second, not once a message
    s->last_rate_error_us = now_us;
    const RateLimit& l = limits_.Of(kind);
    events_->SendError(id, request_id, Refusal::kRateLimited,
                       std::string("rate limited: ") + ToString(kind) + " messages above " +
                           std::to_string(int(l.per_s)) + "/s are dropped");
  }
  return false;
}

void RoomModel::Refuse(SessionId id, uint32_t request_id, Refusal code, const std::string& message,
                       const std::string& reason) {
  std::lock_guard lock(mutex_);
  Session* s = FindLocked(id);
  if (s) RefuseLocked(*s, request_id, code, message, reason);
}

void RoomModel::RefuseLocked(Session& s, uint32_t request_id, Refusal code,
                             const std::string& message, const std::string& reason) {
  ++counters_.refusals[reason];
  events_->SendError(s.id, request_id, code, message);
  if (++s.protocol_errors > limits_.max_protocol_errors) {
    s.closing = true;
    events_->CloseSession(s.id, 1008, "too many bad messages");
  }
}

// ------------------------------------------------------------------ rooms

std::string RoomModel::JoinRefusalLocked(const Room& room, const std::string& token) const {
  auto st = secrets_.room_tokens.find(room.id);
  auto key = secrets_.room_keys.find(room.id);
  const bool has_static = st != secrets_.room_tokens.end() && !st->second.empty();
  const bool has_key = key != secrets_.room_keys.end() && !key->second.empty();
  if (!has_static && !has_key) return "";
  if (token.empty()) return "this room needs a token";
  if (has_static && auth::ConstantTimeEqual(token, st->second)) return "";
  if (!has_key) return "bad token";
  auto claims = auth::VerifyToken(key->second, token, room.id, auth::UnixNow());
  return claims ? "" : claims.error().message;
}

void RoomModel::NoteJoinRefusedLocked(const std::string& why) {
  ++joins_refused_unlogged_;
  last_join_refusal_ = why;
}

void RoomModel::Join(SessionId id, const JoinRequest& j, uint32_t request_id, int64_t now_us) {
  std::lock_guard lock(mutex_);
  Session* s = FindLocked(id);
  if (!s) return;
  const std::string room_text = core::SafeText(j.room, 64);
  auto rit = rooms_.find(j.room);
  if (rit == rooms_.end()) {
    NoteJoinRefusedLocked("room '" + room_text + "' from " + s->peer + ": no such room");
    return RefuseLocked(*s, request_id, Refusal::kUnknownRoom,
                        "join_room: no room '" + room_text + "'", "unknown_room");
  }
  Room& room = *rit->second;
  std::string why = JoinRefusalLocked(room, j.token);
  if (why.empty() && !j.admin_token.empty() && !secrets_.admin_token.empty() &&
      !auth::ConstantTimeEqual(j.admin_token, secrets_.admin_token)) {
    why = "wrong admin token";
  }
  if (!why.empty()) {  // never quoting the token
    NoteJoinRefusedLocked("room '" + room.id + "' from " + s->peer + ": " + why);
    ++counters_.refusals[why == "wrong admin token" ? "bad_admin_token" : "bad_token"];
    events_->SendError(id, request_id, Refusal::kPermissionDenied,
                       "join_room: room '" + room.id + "': " + why);
    if (++s->bad_tokens > limits_.max_bad_tokens) {
      s->closing = true;
      events_->CloseSession(id, 1008, "too many failed joins");
    }
    return;
  }
  LeaveLocked(*s, now_us);
  s->room = room.id;
  s->admin_token = j.admin_token;
  s->name = core::SafeText(j.name, limits_.max_name_bytes);
  if (s->name.find_first_not_of(' ') == std::string::npos) s->name = "viewer-" + std::to_string(id);
  room.viewers[id] = s->name;
  std::vector<SessionId> me{id};
  events_->SendRoomState(me, SnapshotLocked(room, RoomEvent::kSnapshot, {}), request_id);
  ChangedLocked(room, RoomEvent::kViewerJoined, {id, s->name}, id, now_us);
  if (j.auto_subscribe) {
    for (Avatar* a : room.avatars) {
      for (const auto& sd : a->def.streams) {
        if (sd.codec == *j.auto_subscribe) SubscribeLocked(*s, sd.id, request_id);
      }
    }
  }
}

void RoomModel::Leave(SessionId id, int64_t now_us) {
  std::lock_guard lock(mutex_);
  if (Session* s = FindLocked(id)) LeaveLocked(*s, now_us);
}

void RoomModel::LeaveLocked(Session& s, int64_t now_us) {
  if (s.room.empty()) return;
  for (uint32_t sid : std::vector<uint32_t>(s.subscriptions.begin(), s.subscriptions.end()))
    UnsubscribeLocked(s, sid);
  ReleaseHeldLocked(s, now_us);
  Room& room = *rooms_[s.room];
  room.viewers.erase(s.id);
  ChangedLocked(room, RoomEvent::kViewerLeft, {s.id, s.name}, 0, now_us);
  s.room.clear();
  s.unjoined_since_us = now_us;
}

void RoomModel::Subscribe(SessionId id, uint32_t stream_id, uint32_t request_id) {
  std::lock_guard lock(mutex_);
  Session* s = FindLocked(id);
  if (!s) return;
  if (s->room.empty())
    return RefuseLocked(*s, request_id, Refusal::kNotInRoom, "subscribe: join a room first",
                        "stream");
  auto it = streams_.find(stream_id);
  if (it == streams_.end() || it->second.avatar->room != s->room) {
    return RefuseLocked(
        *s, request_id, Refusal::kUnknownStream,
        "subscribe: stream " + std::to_string(stream_id) + " is not in room '" + s->room + "'",
        "stream");
  }
  SubscribeLocked(*s, stream_id, request_id);
}

void RoomModel::SubscribeLocked(Session& s, uint32_t stream_id, uint32_t request_id) {
  if (!s.subscriptions.insert(stream_id).second) return;
  Stream& st = streams_[stream_id];
  st.subscribers.push_back(s.id);
  events_->Subscribed(s.id, stream_id, request_id, int(st.subscribers.size()));
}

void RoomModel::Unsubscribe(SessionId id, uint32_t stream_id) {
  std::lock_guard lock(mutex_);
  if (Session* s = FindLocked(id)) UnsubscribeLocked(*s, stream_id);
}

void RoomModel::UnsubscribeLocked(Session& s, uint32_t stream_id) {
  if (!s.subscriptions.erase(stream_id)) return;
  Stream& st = streams_[stream_id];
  std::erase(st.subscribers, s.id);
  events_->Unsubscribed(s.id, stream_id, int(st.subscribers.size()));
}

bool RoomModel::IsSubscribed(SessionId id, uint32_t stream_id) const {
  std::lock_guard lock(mutex_);
  auto it = sessions_.find(id);
  return it != sessions_.end() && it->second->subscriptions.count(stream_id);
}

void RoomModel::Ack(SessionId id, uint32_t frame_id) {
  std::lock_guard lock(mutex_);
  if (Session* s = FindLocked(id)) s->last_ack = frame_id;
}

void RoomModel::ReportRtt(SessionId id, int64_t rtt_us) {
  if (rtt_us < 0 || rtt_us > kMaxReportedRttUs) return;  // nonsense is ignored, not stored
  std::lock_guard lock(mutex_);
  if (Session* s = FindLocked(id)) s->rtt_us = rtt_us;
}

// ------------------------------------------------------------------ avatars

RoomModel::Avatar* RoomModel::AvatarOfRoomLocked(Session& s, const std::string& avatar_id,
                                              uint32_t request_id, const std::string& action) {
  auto it = avatars_.find(avatar_id);
  if (it != avatars_.end() && !s.room.empty() && it->second->room == s.room) return it->second.get();
  RefuseLocked(s, request_id, s.room.empty() ? Refusal::kNotInRoom : Refusal::kUnknownAvatar,
               action + ": avatar '" + core::SafeText(avatar_id, 64) + "' is not in your room",
               "avatar");
  return nullptr;
}

std::optional<std::string> RoomModel::AvatarInRoom(SessionId id, const std::string& avatar_id,
                                                   uint32_t request_id, const std::string& action) {
  std::lock_guard lock(mutex_);
  Session* s = FindLocked(id);
  if (!s || !AvatarOfRoomLocked(*s, avatar_id, request_id, action)) return std::nullopt;
  return avatar_id;
}

std::vector<std::string> RoomModel::AvatarsInRoom(SessionId id) const {
  std::lock_guard lock(mutex_);
  std::vector<std::string> out;
  auto it = sessions_.find(id);
  if (it == sessions_.end() || it->second->room.empty()) return out;
  for (const Avatar* a : rooms_.at(it->second->room)->avatars) out.push_back(a->def.id);
  return out;
}

bool RoomModel::IsAdminLocked(const Session& s) const {
  return !secrets_.admin_token.empty() && !s.admin_token.empty() &&
         auth::ConstantTimeEqual(s.admin_token, secrets_.admin_token);
}

bool RoomModel::MayControlLocked(const Session& s) const {
  return secrets_.admin_token.empty() || IsAdminLocked(s);
}

bool RoomModel::RequireControl(SessionId id, uint32_t request_id, const std::string& action) {
  std::lock_guard lock(mutex_);
  Session* s = FindLocked(id);
  if (!s) return false;
  if (MayControlLocked(*s)) return true;
  RefuseLocked(*s, request_id, Refusal::kPermissionDenied,
               action + ": needs the admin token (JoinRoom.admin_token)", "not_admin");
  return false;
}

bool RoomModel::SetCamera(SessionId id, const std::string& avatar_id, const Camera& c,
                          uint32_t request_id, int64_t now_us) {
  std::lock_guard lock(mutex_);
  Session* s = FindLocked(id);
  if (!s) return false;
  Avatar* found = AvatarOfRoomLocked(*s, avatar_id, request_id, "set_camera");
  if (!found) return false;
  auto finite = [](float v) { return std::isfinite(v); };
  if (!finite(c.yaw_deg) || !finite(c.pitch_deg) || !finite(c.distance) || !finite(c.fov_deg) ||
      std::fabs(c.yaw_deg) > 360 || std::fabs(c.pitch_deg) > 89 || c.distance < 0 ||
      c.distance > 10 || c.fov_deg < 0 || c.fov_deg > 120 || (c.fov_deg > 0 && c.fov_deg < 5)) {
    RefuseLocked(
        *s, request_id, Refusal::kInvalidArgument,
        "set_camera: need |yaw| <= 360, |pitch| <= 89, distance 0..10 m, fov 0 or 5..120 degrees",
        "argument");
    return false;
  }
  Avatar& a = *found;
  if (a.camera == c) return true;
  a.camera = c;
  ChangedLocked(*rooms_[a.room], RoomEvent::kAvatarChanged, {}, 0, now_us);
  return true;
}

bool RoomModel::TakeManual(SessionId id, const std::string& avatar_id, uint32_t request_id,
                           int64_t now_us) {
  std::lock_guard lock(mutex_);
  Session* s = FindLocked(id);
  if (!s) return false;
  Avatar* found = AvatarOfRoomLocked(*s, avatar_id, request_id, "set_blendshapes");
  if (!found) return false;
  Avatar& a = *found;
  if (a.holder == id) return true;
  if (a.holder != 0 && !IsAdminLocked(*s)) {
    auto holder = sessions_.find(a.holder);
    std::string who = holder != sessions_.end() ? holder->second->name : "another viewer";
    RefuseLocked(*s, request_id, Refusal::kPermissionDenied,
                 "set_blendshapes: '" + a.def.id + "' is under manual control by " + who +
                     " (an admin may take it)",
                 "held");
    return false;
  }
  a.holder = id;  // free, or an admin taking it over
  ChangedLocked(*rooms_[a.room], RoomEvent::kAvatarChanged, {}, 0, now_us);
  return true;
}

bool RoomModel::ReleaseManual(SessionId id, const std::string& avatar_id, uint32_t request_id,
                              int64_t now_us) {
  std::lock_guard lock(mutex_);
  Session* s = FindLocked(id);
  if (!s) return false;
  Avatar* found = AvatarOfRoomLocked(*s, avatar_id, request_id, "set_blendshapes");
  if (!found) return false;
  Avatar& a = *found;
  if (a.holder == 0) return false;
  if (a.holder != id && !IsAdminLocked(*s)) {
    RefuseLocked(*s, request_id, Refusal::kPermissionDenied,
                 "set_blendshapes: '" + a.def.id + "' is under another viewer's manual control",
                 "held");
    return false;
  }
  a.holder = 0;
  ChangedLocked(*rooms_[a.room], RoomEvent::kAvatarChanged, {}, 0, now_us);
  return true;
}

void RoomModel::ReleaseHeldLocked(Session& s, int64_t now_us) {
  for (auto& [aid, a] : avatars_) {
    if (a->holder != s.id) continue;
    a->holder = 0;
    events_->ManualControlEnded(aid);
    ChangedLocked(*rooms_[a->room], RoomEvent::kAvatarChanged, {}, 0, now_us);
  }
}

// ------------------------------------------------------------------ voice

std::optional<std::vector<SessionId>> RoomModel::AudioTargets(SessionId id,
                                                              const std::string& avatar_id,
                                                              size_t bytes, uint32_t request_id,
                                                              int64_t now_us) {
  std::lock_guard lock(mutex_);
  Session* s = FindLocked(id);
  if (!s) return std::nullopt;
  if (s->room.empty()) {
    ++counters_.audio_refused;
    RefuseLocked(*s, request_id, Refusal::kNotInRoom, "send_audio: join a room first", "audio");
    return std::nullopt;
  }
  if (bytes == 0 || bytes > limits_.max_audio_bytes) {
    ++counters_.audio_refused;
    RefuseLocked(*s, request_id, Refusal::kInvalidArgument,
                 "send_audio: an Opus packet is 1.." + std::to_string(limits_.max_audio_bytes) +
                     " bytes, got " + std::to_string(bytes),
                 "audio");
    return std::nullopt;
  }
  if (!avatar_id.empty() && !AvatarOfRoomLocked(*s, avatar_id, request_id, "send_audio")) {
    ++counters_.audio_refused;
    return std::nullopt;
  }
  Room& room = *rooms_[s->room];
  if (!room.voice || s->muted) {
    // A client may not have seen the change yet: drop without counting it as misbehaviour, and
    // say why once a second.
    ++counters_.audio_refused;
    if (now_us - s->last_audio_error_us >= 1'000'000) {
      s->last_audio_error_us = now_us;
      events_->SendError(id, request_id, Refusal::kPermissionDenied,
                         !room.voice ? "send_audio: voice is off in room '" + room.id + "'"
                                     : "send_audio: an admin muted you");
    }
    return std::nullopt;
  }
  std::vector<SessionId> to;
  for (const auto& [vid, name] : room.viewers) {
    if (vid != id) to.push_back(vid);
  }
  ++counters_.audio_forwarded;
  return to;
}

bool RoomModel::Mute(SessionId id, SessionId target, bool muted, uint32_t request_id,
                     int64_t now_us) {
  std::lock_guard lock(mutex_);
  Session* s = FindLocked(id);
  if (!s) return false;
  if (!MayControlLocked(*s)) {
    RefuseLocked(*s, request_id, Refusal::kPermissionDenied,
                 "mute_participant: needs the admin token (JoinRoom.admin_token)", "not_admin");
    return false;
  }
  auto it = sessions_.find(target);
  if (s->room.empty() || it == sessions_.end() || it->second->room != s->room) {
    RefuseLocked(*s, request_id, Refusal::kInvalidArgument,
                 "mute_participant: session " + std::to_string(target) + " is not in your room",
                 "argument");
    return false;
  }
  if (it->second->muted == muted) return true;
  it->second->muted = muted;
  ChangedLocked(*rooms_[s->room], RoomEvent::kChanged, {}, 0, now_us);
  return true;
}

void RoomModel::SetAvatarStatus(const std::string& avatar_id, bool mocap_live, bool recording,
                                int64_t now_us) {
  std::lock_guard lock(mutex_);
  auto it = avatars_.find(avatar_id);
  if (it == avatars_.end()) return;
  Avatar& a = *it->second;
  if (a.mocap_live == mocap_live && a.recording == recording) return;
  a.mocap_live = mocap_live;
  a.recording = recording;
  ChangedLocked(*rooms_[a.room], RoomEvent::kAvatarChanged, {}, 0, now_us);
}

// ------------------------------------------------------------------ room state

void RoomModel::ChangedLocked(Room& room, RoomEvent event, const ViewerRef& who, SessionId except,
                              int64_t now_us) {
  if (room.pending++ == 0) {
    room.pending_event = event;
    room.pending_viewer = who;
    room.pending_except = except;
  } else {
    room.pending_event = RoomEvent::kChanged;
    room.pending_viewer = {};
    room.pending_except = 0;
  }
  room.dirty = true;
  if (now_us - room.last_broadcast_us >= limits_.room_state_interval_us)
    BroadcastLocked(room, now_us);
}

void RoomModel::BroadcastLocked(Room& room, int64_t now_us) {
  std::vector<SessionId> to;
  for (const auto& [vid, name] : room.viewers) {
    if (vid != room.pending_except) to.push_back(vid);
  }
  RoomSnapshot snap = SnapshotLocked(room, room.pending_event, room.pending_viewer);
  room.dirty = false;
  room.pending = 0;
  room.last_broadcast_us = now_us;
  if (!to.empty()) events_->SendRoomState(to, snap, 0);
}

RoomSnapshot RoomModel::SnapshotLocked(const Room& room, RoomEvent event,
                                       const ViewerRef& who) const {
  RoomSnapshot rs;
  rs.room = room.id;
  rs.event = event;
  rs.viewer = who;
  for (const Avatar* a : room.avatars) {
    AvatarView v{a->def.id, a->def.name, a->def.streams, a->mocap_live, a->recording,
                 a->camera, {}};
    if (a->holder) {
      auto it = sessions_.find(a->holder);
      v.manual_holder = {a->holder, it != sessions_.end() ? it->second->name : ""};
    }
    rs.avatars.push_back(std::move(v));
  }
  for (const auto& [vid, name] : room.viewers) {
    auto it = sessions_.find(vid);
    rs.viewers.push_back({vid, name, it != sessions_.end() && it->second->muted});
  }
  return rs;
}

RoomSnapshot RoomModel::Snapshot(const std::string& room_id) const {
  std::lock_guard lock(mutex_);
  auto it = rooms_.find(room_id);
  return it == rooms_.end() ? RoomSnapshot{}
                            : SnapshotLocked(*it->second, RoomEvent::kSnapshot, {});
}

// ------------------------------------------------------------------ periodic and reload

void RoomModel::Tick(int64_t now_us) {
  std::lock_guard lock(mutex_);
  for (auto& [id, s] : sessions_) {
    if (s->closing || !s->room.empty() || now_us - s->unjoined_since_us < limits_.join_timeout_us)
      continue;
    s->closing = true;
    ++counters_.closed_join_timeout;
    events_->CloseSession(
        id, 1008,
        "no JoinRoom within " + std::to_string(limits_.join_timeout_us / 1'000'000) + " s");
  }
  for (auto& [rid, room] : rooms_) {
    if (room->dirty && now_us - room->last_broadcast_us >= limits_.room_state_interval_us)
      BroadcastLocked(*room, now_us);
  }
  if (joins_refused_unlogged_ > 0 && now_us - last_refusal_log_us_ >= 10'000'000) {
    SPLATCAST_LOG_INFO("rooms", "{} join(s) refused since the last report; latest: {}",
                       joins_refused_unlogged_, last_join_refusal_);
    joins_refused_unlogged_ = 0;
    last_refusal_log_us_ = now_us;
  }
}

void RoomModel::ApplySecrets(Secrets secrets, int64_t now_us) {
  std::lock_guard lock(mutex_);
  std::vector<Session*> could;
  for (auto& [id, s] : sessions_) {
    if (!s->room.empty() && MayControlLocked(*s)) could.push_back(s.get());
  }
  secrets_ = std::move(secrets);
  for (Session* s : could) {
    if (MayControlLocked(*s)) continue;
    ++counters_.admin_revoked;
    events_->SendError(s->id, 0, Refusal::kPermissionDenied,
                       "admin rights ended: the admin token changed; rejoin with the new one");
    ReleaseHeldLocked(*s, now_us);
  }
}

// ------------------------------------------------------------------ reads

std::vector<SessionId> RoomModel::Subscribers(uint32_t stream_id) const {
  std::lock_guard lock(mutex_);
  auto it = streams_.find(stream_id);
  return it == streams_.end() ? std::vector<SessionId>{} : it->second.subscribers;
}

std::vector<SessionId> RoomModel::Sessions() const {
  std::lock_guard lock(mutex_);
  std::vector<SessionId> out;
  for (const auto& [id, s] : sessions_) out.push_back(id);
  return out;
}

std::vector<SessionInfo> RoomModel::JoinedSessions() const {
  std::lock_guard lock(mutex_);
  std::vector<SessionInfo> out;
  for (const auto& [id, s] : sessions_) {
    if (!s->room.empty()) out.push_back({id, s->room, s->last_ack, s->rtt_us});
  }
  return out;
}

std::map<std::string, size_t> RoomModel::ViewersPerRoom() const {
  std::lock_guard lock(mutex_);
  std::map<std::string, size_t> out;
  for (const auto& [id, r] : rooms_) out[id] = r->viewers.size();
  return out;
}

ModelCounters RoomModel::Counters() const {
  std::lock_guard lock(mutex_);
  return counters_;
}

}  // namespace splatcast::rooms
