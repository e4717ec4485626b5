// The session layer of splatcastd: sessions, joins, roles, manual-control ownership, per-session
// rate limits and coalesced room state, as plain C++ on an injected clock. No sockets, no
// protobuf: the daemon turns client messages into these calls and RoomEvents into messages.
//
// Thread-safe: one mutex guards the whole model. RoomEvents are called with it held, so they
// must only queue work (send, close) and never call back into the model.
#pragma once

#include <splatcast/core/result.h>
#include <splatcast/rooms/rate_limit.h>

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace splatcast::rooms {

using SessionId = uint64_t;

enum class Codec { kH264, kJpeg };

struct Camera {
  float yaw_deg = 0, pitch_deg = 0, distance = 0, fov_deg = 0;
  bool operator==(const Camera&) const = default;
};

struct StreamDef {
  uint32_t id = 0;
  Codec codec = Codec::kH264;
};

struct AvatarDef {
  std::string id;
  std::string name;
  std::vector<StreamDef> streams;
  Camera camera;  // the initial orbit camera
};

struct RoomDef {
  std::string id;
  std::vector<AvatarDef> avatars;
  bool voice = true;  // participants may send audio
};

// Who may join a room, and who is an admin; replaced as a whole on reload.
struct Secrets {
  std::string admin_token;                                // "" = control actions are open
  std::map<std::string, std::string> room_tokens;         // room -> static token ("" = none)
  std::map<std::string, std::vector<uint8_t>> room_keys;  // room -> HMAC key of signed tokens
};

struct ViewerRef {
  SessionId id = 0;  // 0 = nobody
  std::string name;
  bool muted = false;  // an admin muted this participant's voice
};

struct AvatarView {
  std::string id;
  std::string name;
  std::vector<StreamDef> streams;
  bool mocap_live = false;
  bool recording = false;
  Camera camera;
  ViewerRef manual_holder;  // the session whose manual blendshapes drive it (id 0 = mocap)
};

enum class RoomEvent { kSnapshot, kViewerJoined, kViewerLeft, kAvatarChanged, kChanged };

struct RoomSnapshot {
  std::string room;
  RoomEvent event = RoomEvent::kSnapshot;  // kChanged: several changes since the last one
  ViewerRef viewer;                        // who joined or left (kViewerJoined / kViewerLeft)
  std::vector<AvatarView> avatars;
  std::vector<ViewerRef> viewers;
};

// Why a request was refused (mirrors the protocol's Error codes).
enum class Refusal {
  kBadMessage,
  kUnknownRoom,
  kPermissionDenied,
  kNotInRoom,
  kUnknownStream,
  kUnknownAvatar,
  kInvalidArgument,
  kUnavailable,
  kRateLimited,
};

// Rate-limit classes of client messages.
enum class MessageKind { kState, kManual, kKeyframe, kPing, kOther, kAudio };
inline constexpr int kNumMessageKinds = 6;
const char* ToString(MessageKind kind);

struct Limits {
  RateLimit messages{1000, 2000};  // every message (acks: one per frame and stream)
  RateLimit state{60, 120};        // join, leave, subscribe, camera, recording, replay, binding
  RateLimit manual{90, 180};       // set_blendshapes (a replay from the page sends 60/s)
  RateLimit keyframe{4, 8};
  RateLimit ping{10, 20};
  RateLimit audio{60, 100};       // SendAudio: 50 packets/s of 20 ms, plus jitter
  // Dropped messages also drain this bucket; once it is empty the session is closed (1008).
  RateLimit abuse{60, 500};
  int64_t join_timeout_us = 10'000'000;      // an unjoined session is closed after this
  int64_t room_state_interval_us = 100'000;  // room-wide snapshots at most this often
  int max_protocol_errors = 20;              // refused requests before the session is closed
  int max_bad_tokens = 5;                    // failed joins before the session is closed
  size_t max_name_bytes = 64;
  size_t max_audio_bytes = 1275;  // the largest Opus packet (RFC 6716)
  const RateLimit& Of(MessageKind kind) const;  // kOther: `messages`
  Status Validate() const;
};

struct JoinRequest {
  std::string room;
  std::string token;
  std::string admin_token;
  std::string name;
  std::optional<Codec> auto_subscribe;
};

// What the model asks the daemon to do. Called with the model's lock held.
class RoomEvents {
 public:
  virtual ~RoomEvents() = default;
  virtual void SendRoomState(std::span<const SessionId> to, const RoomSnapshot& state,
                             uint32_t request_id) = 0;
  virtual void SendError(SessionId to, uint32_t request_id, Refusal code,
                         const std::string& message) = 0;
  virtual void CloseSession(SessionId id, uint16_t code, const std::string& reason) = 0;
  // A subscription began: reset the session's stream, send its config, then ask for a keyframe.
  virtual void Subscribed(SessionId id, uint32_t stream_id, uint32_t request_id, int viewers) = 0;
  virtual void Unsubscribed(SessionId id, uint32_t stream_id, int viewers) = 0;
  // The holder of manual control left or lost it: the avatar goes back to mocap.
  virtual void ManualControlEnded(const std::string& avatar_id) = 0;
};

struct ModelCounters {
  std::map<std::string, uint64_t> refusals;  // by reason (metric label)
  uint64_t rate_limited[kNumMessageKinds] = {};
  uint64_t closed_rate_limit = 0;
  uint64_t closed_join_timeout = 0;
  uint64_t admin_revoked = 0;
  uint64_t audio_forwarded = 0;  // packets handed on (to any number of listeners)
  uint64_t audio_refused = 0;    // muted, voice off, too large or not joined
};

struct SessionInfo {
  SessionId id = 0;
  std::string room;
  uint32_t last_ack = 0;
  int64_t rtt_us = 0;  // as the client last reported it (Ping.last_rtt_us), 0 = none
};

// Reported round trips above this are ignored (a client's clock jump, or nonsense).
inline constexpr int64_t kMaxReportedRttUs = 60'000'000;

class RoomModel {
 public:
  RoomModel(Limits limits, std::vector<RoomDef> rooms, RoomEvents* events);
  ~RoomModel();

  // ---- connections
  void Open(SessionId id, const std::string& peer, int64_t now_us);
  void Close(SessionId id, int64_t now_us);  // the connection is gone
  // Charges one message of `kind` to the session's buckets. False: drop it (the session was told,
  // at most once a second, or closed for sustained abuse).
  bool Admit(SessionId id, MessageKind kind, uint32_t request_id, int64_t now_us);
  // A refused request: counted by `reason`, answered, and the session closed after too many.
  void Refuse(SessionId id, uint32_t request_id, Refusal code, const std::string& message,
              const std::string& reason);

  // ---- rooms
  void Join(SessionId id, const JoinRequest& request, uint32_t request_id, int64_t now_us);
  void Leave(SessionId id, int64_t now_us);
  void Subscribe(SessionId id, uint32_t stream_id, uint32_t request_id);
  void Unsubscribe(SessionId id, uint32_t stream_id);
  bool IsSubscribed(SessionId id, uint32_t stream_id) const;
  void Ack(SessionId id, uint32_t frame_id);
  // The round trip the client measured on its last Ping/Pong; negative or > 60 s is ignored.
  void ReportRtt(SessionId id, int64_t rtt_us);

  // ---- avatars
  // The avatar id when it is in the session's room; else refuses (kNotInRoom before a join,
  // kUnknownAvatar after).
  std::optional<std::string> AvatarInRoom(SessionId id, const std::string& avatar_id,
                                          uint32_t request_id, const std::string& action);
  std::vector<std::string> AvatarsInRoom(SessionId id) const;  // empty when not joined
  // Control actions (recording, replay, manual, binding): admin, or open when no admin token.
  bool RequireControl(SessionId id, uint32_t request_id, const std::string& action);
  // Validates and stores the avatar's camera; false (and refused) when out of range.
  bool SetCamera(SessionId id, const std::string& avatar_id, const Camera& camera,
                 uint32_t request_id, int64_t now_us);
  // Manual control: the session takes the avatar (free, its own, or an admin taking it over).
  bool TakeManual(SessionId id, const std::string& avatar_id, uint32_t request_id, int64_t now_us);
  // Gives the avatar back to mocap (its holder or an admin); true when it was held.
  bool ReleaseManual(SessionId id, const std::string& avatar_id, uint32_t request_id,
                     int64_t now_us);

  // ---- voice
  // Who hears a SendAudio of `bytes` from this session: the room's other participants. nullopt:
  // refused (not joined, voice off, muted, too large, unknown avatar); the sender is told at most
  // once a second, and a muted client that keeps sending is not counted as misbehaving.
  std::optional<std::vector<SessionId>> AudioTargets(SessionId id, const std::string& avatar_id,
                                                     size_t bytes, uint32_t request_id,
                                                     int64_t now_us);
  // Admin (or anyone when no admin token is set): mutes or unmutes a participant of its room.
  bool Mute(SessionId id, SessionId target, bool muted, uint32_t request_id, int64_t now_us);

  // Liveness and recording, as the daemon sees them; a change reaches the room (coalesced).
  void SetAvatarStatus(const std::string& avatar_id, bool mocap_live, bool recording,
                       int64_t now_us);

  // ---- periodic and reload
  // Join deadlines, due coalesced snapshots, aggregated refusal logs. Call every ~20 ms.
  void Tick(int64_t now_us);
  // New tokens and admin token; sessions whose admin token no longer matches lose admin rights.
  void ApplySecrets(Secrets secrets, int64_t now_us);

  // ---- reads
  std::vector<SessionId> Subscribers(uint32_t stream_id) const;
  std::vector<SessionId> Sessions() const;
  std::vector<SessionInfo> JoinedSessions() const;
  std::map<std::string, size_t> ViewersPerRoom() const;
  RoomSnapshot Snapshot(const std::string& room_id) const;
  ModelCounters Counters() const;

 private:
  struct Session;
  struct Avatar;
  struct Room;
  struct Stream;

  Session* FindLocked(SessionId id);
  // The avatar when it is in the session's room; else refuses the request and returns null.
  Avatar* AvatarOfRoomLocked(Session& s, const std::string& avatar_id, uint32_t request_id,
                             const std::string& action);
  void RefuseLocked(Session& s, uint32_t request_id, Refusal code, const std::string& message,
                    const std::string& reason);
  void LeaveLocked(Session& s, int64_t now_us);
  void SubscribeLocked(Session& s, uint32_t stream_id, uint32_t request_id);
  void UnsubscribeLocked(Session& s, uint32_t stream_id);
  std::string JoinRefusalLocked(const Room& room, const std::string& token) const;
  bool IsAdminLocked(const Session& s) const;
  bool MayControlLocked(const Session& s) const;
  void ReleaseHeldLocked(Session& s, int64_t now_us);
  // A room-wide change: broadcast now if the last snapshot is old enough, else when Tick finds it
  // due.
  void ChangedLocked(Room& room, RoomEvent event, const ViewerRef& who, SessionId except,
                     int64_t now_us);
  void BroadcastLocked(Room& room, int64_t now_us);
  RoomSnapshot SnapshotLocked(const Room& room, RoomEvent event, const ViewerRef& who) const;
  void NoteJoinRefusedLocked(const std::string& why);

  const Limits limits_;
  RoomEvents* const events_;
  mutable std::mutex mutex_;
  std::map<SessionId, std::unique_ptr<Session>> sessions_;
  std::map<std::string, std::unique_ptr<Room>> rooms_;
  std::map<std::string, std::unique_ptr<Avatar>> avatars_;
  std::map<uint32_t, Stream> streams_;
  Secrets secrets_;
  ModelCounters counters_;
  // Refused joins are logged as a count every 10 s, never one line per guess.
  uint64_t joins_refused_unlogged_ = 0;
  std::string last_join_refusal_;
  int64_t last_refusal_log_us_ = 0;
};

}  // namespace splatcast::rooms
