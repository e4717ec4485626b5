#include "config.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <functional>
#include <set>

#include <splatcast/core/file.h>
#include <splatcast/rooms/rate_limit.h>

namespace splatcast::server {
namespace {

Error Bad(const std::string& source, const std::string& key, const std::string& problem) {
  return MakeError(ErrorCode::kInvalidArgument, source + ": " + key + ": " + problem);
}

Result<int> ToInt(const std::string& s) {
  int v = 0;
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || p != s.data() + s.size()) return Unexpected(ErrorCode::kParse, "expected an integer, got '" + s + "'");
  return v;
}
Result<float> ToFloat(const std::string& s) {
  try {
    size_t n = 0;
    float v = std::stof(s, &n);
    if (n != s.size() || !std::isfinite(v)) throw std::invalid_argument(s);
    return v;
  } catch (...) {
    return Unexpected(ErrorCode::kParse, "expected a number, got '" + s + "'");
  }
}
Result<bool> ToBool(const std::string& s) {
  if (s == "true" || s == "yes" || s == "on" || s == "1") return true;
  if (s == "false" || s == "no" || s == "off" || s == "0") return false;
  return Unexpected(ErrorCode::kParse, "expected true or false, got '" + s + "'");
}

struct Scalar {
  ConfigKey doc;
  std::function<Status(ServerConfig&, const std::string&)> set;
};

template <typename T, typename F>
Scalar Make(std::string_view key, std::string_view type, std::string_view def, std::string_view help, T ServerConfig::*member, F parse) {
  return {{key, type, def, help}, [member, parse](ServerConfig& c, const std::string& v) -> Status {
            auto r = parse(v);
            if (!r) return Unexpected(r.error());
            c.*member = *r;
            return Ok();
          }};
}
auto kStr = [](const std::string& s) -> Result<std::string> { return s; };

const std::vector<Scalar>& Scalars() {
  static const std::vector<Scalar> table = {
      Make("server.bind", "string", "0.0.0.0", "address to listen on for HTTP and WebSocket", &ServerConfig::bind, kStr),
      Make("server.port", "int", "8080", "HTTP/WebSocket port (0 = any free port)", &ServerConfig::port, ToInt),
      Make("server.static_dir", "string", "client_web/dist", "web client served at /; a placeholder page when it has no index.html", &ServerConfig::static_dir, kStr),
      Make("server.tls_cert", "string", "\"\"", "PEM certificate; with tls_key, serve HTTPS/WSS only", &ServerConfig::tls_cert, kStr),
      Make("server.tls_key", "string", "\"\"", "PEM private key for tls_cert", &ServerConfig::tls_key, kStr),
      Make("server.max_message_bytes", "int", "65536", "larger client messages close the connection (1009)", &ServerConfig::max_message_bytes, ToInt),
      Make("server.max_sessions", "int", "1000", "WebSocket connections beyond this are refused", &ServerConfig::max_sessions, ToInt),
      Make("server.stall_timeout_ms", "int", "3000", "a client with queued data and no progress this long is dropped", &ServerConfig::stall_timeout_ms, ToInt),
      Make("server.max_queue_bytes", "int", "2097152", "per-client queued video bytes before it skips to the next keyframe", &ServerConfig::max_queue_bytes, ToInt),
      Make("server.max_queued_frames", "int", "6", "per-client queued frames of one stream before it skips to the next keyframe", &ServerConfig::max_queued_frames, ToInt),
      Make("server.send_buffer_bytes", "int", "262144", "kernel send buffer per WebSocket (SO_SNDBUF; 0 = kernel default): small keeps lag in the server's queue", &ServerConfig::send_buffer_bytes, ToInt),
      Make("server.stats_interval_s", "int", "10", "period of the one-line stats log (0 = off)", &ServerConfig::stats_interval_s, ToInt),
      Make("server.client_stats_interval_s", "int", "2", "period of the Stats message to each client (0 = off)", &ServerConfig::client_stats_interval_s, ToInt),
      Make("server.max_protocol_errors", "int", "20", "bad messages tolerated per connection before it is closed (1008)", &ServerConfig::max_protocol_errors, ToInt),
      Make("server.max_active_rooms", "int", "0", "rooms with viewers this pod renders at once before /readyz fails (0 = no limit)", &ServerConfig::max_active_rooms, ToInt),
      Make("server.ready_below", "float", "0.9", "/readyz answers 503 once sessions or active rooms reach this share of their limit", &ServerConfig::ready_below, ToFloat),
      Make("server.drain_timeout_s", "int", "20", "SIGTERM: at most this long to tell clients, finish recordings and flush queues", &ServerConfig::drain_timeout_s, ToInt),
      Make("server.token_key_file", "string", "\"\"", "HMAC key for signed room tokens (\"\" = $SPLATCAST_TOKEN_KEY_FILE if set)", &ServerConfig::token_key_file, kStr),
      Make("server.admin_token_file", "string", "\"\"", "admin token for control actions (\"\" = $SPLATCAST_ADMIN_TOKEN_FILE if set; none = open)", &ServerConfig::admin_token_file, kStr),
      Make("server.join_timeout_s", "int", "10", "a connection that has not joined a room this long after opening (or leaving one) is closed (1008)", &ServerConfig::join_timeout_s, ToInt),
      Make("server.max_connections_per_ip", "int", "200", "WebSocket connections from one IP address beyond this are refused (0 = no cap)", &ServerConfig::max_connections_per_ip, ToInt),
      Make("server.room_state_interval_ms", "int", "100", "room-wide RoomState at most this often; changes in between are coalesced", &ServerConfig::room_state_interval_ms, ToInt),
      Make("server.advertise_host", "string", "\"\"", "address phones are told to send mocap to (the \"Connect your phone\" panel); \"\" = each listener's bind address, or this machine's non-loopback IPv4 addresses", &ServerConfig::advertise_host, kStr),
      Make("limits.messages_per_s", "float", "1000", "per session: client messages of any kind per second (acks are one per frame and stream)", &ServerConfig::rate_messages_per_s, ToFloat),
      Make("limits.messages_burst", "float", "2000", "per session: burst of messages of any kind", &ServerConfig::rate_messages_burst, ToFloat),
      Make("limits.state_per_s", "float", "60", "per session: state changes per second (join, leave, subscribe, camera, recording, replay, binding)", &ServerConfig::rate_state_per_s, ToFloat),
      Make("limits.state_burst", "float", "120", "per session: burst of state changes", &ServerConfig::rate_state_burst, ToFloat),
      Make("limits.manual_per_s", "float", "90", "per session: SetBlendshapes per second (a replay from the page sends 60)", &ServerConfig::rate_manual_per_s, ToFloat),
      Make("limits.manual_burst", "float", "180", "per session: burst of SetBlendshapes", &ServerConfig::rate_manual_burst, ToFloat),
      Make("limits.keyframe_per_s", "float", "4", "per session: RequestKeyframe per second", &ServerConfig::rate_keyframe_per_s, ToFloat),
      Make("limits.keyframe_burst", "float", "8", "per session: burst of RequestKeyframe", &ServerConfig::rate_keyframe_burst, ToFloat),
      Make("limits.ping_per_s", "float", "10", "per session: Ping per second", &ServerConfig::rate_ping_per_s, ToFloat),
      Make("limits.ping_burst", "float", "20", "per session: burst of Ping", &ServerConfig::rate_ping_burst, ToFloat),
      Make("limits.audio_per_s", "float", "60", "per session: SendAudio packets per second (20 ms Opus frames are 50)", &ServerConfig::rate_audio_per_s, ToFloat),
      Make("limits.audio_burst", "float", "100", "per session: burst of SendAudio", &ServerConfig::rate_audio_burst, ToFloat),
      Make("limits.abuse_per_s", "float", "60", "dropped messages per second a session may keep sending; past abuse_burst more, it is closed (1008)", &ServerConfig::rate_abuse_per_s, ToFloat),
      Make("limits.abuse_burst", "float", "500", "dropped messages beyond the abuse rate before the session is closed", &ServerConfig::rate_abuse_burst, ToFloat),
      Make("render.fps", "int", "30", "frames per second per avatar (30 or 60 typical)", &ServerConfig::fps, ToInt),
      Make("render.width", "int", "512", "stream width in pixels (even)", &ServerConfig::width, ToInt),
      Make("render.height", "int", "512", "stream height in pixels (even)", &ServerConfig::height, ToInt),
      Make("render.smoothing", "bool", "false", "One-Euro filter on the mocap channels", &ServerConfig::smoothing, ToBool),
      Make("render.smoothing_min_cutoff", "float", "1.0", "One-Euro minimum cutoff, Hz (lower = smoother)", &ServerConfig::smoothing_min_cutoff, ToFloat),
      Make("render.smoothing_beta", "float", "0.3", "One-Euro speed coefficient (higher = less lag)", &ServerConfig::smoothing_beta, ToFloat),
      Make("render.backend", "string", "auto", "auto (OpenGL on a hardware GPU, else CPU), gl or cpu", &ServerConfig::render_backend, kStr),
      Make("render.threads", "int", "0", "CPU renderer threads per avatar (0 = all cores)", &ServerConfig::render_threads, ToInt),
      Make("encode.bitrate_kbps", "int", "2500", "H.264 CBR bitrate per stream", &ServerConfig::bitrate_kbps, ToInt),
      Make("encode.vbv_frames", "float", "1.5", "H.264 VBV buffer in frame-times of the bitrate", &ServerConfig::vbv_frames, ToFloat),
      Make("encode.min_idr_interval_ms", "int", "250", "keyframe requests closer together than this are deferred", &ServerConfig::min_idr_interval_ms, ToInt),
      Make("encode.jpeg", "bool", "true", "also offer a JPEG stream per avatar (encoded only while watched)", &ServerConfig::jpeg, ToBool),
      Make("encode.jpeg_quality", "int", "75", "JPEG quality 1..100", &ServerConfig::jpeg_quality, ToInt),
      Make("encode.threads", "int", "1", "x264 threads per stream", &ServerConfig::encode_threads, ToInt),
      Make("recording.enabled", "bool", "true", "allow StartRecording / StartReplay", &ServerConfig::recording_enabled, ToBool),
      Make("recording.dir", "string", "recordings", "where recordings are written and replays are read", &ServerConfig::recording_dir, kStr),
      Make("recording.flush_frames", "int", "30", "rows between flushes (30 at 60 Hz = 0.5 s lost at most)", &ServerConfig::recording_flush_frames, ToInt),
      Make("recording.max_mb", "float", "1024", "no new recording, and the running ones stop, once the directory holds this many MB", &ServerConfig::recording_max_mb, ToFloat),
      Make("recording.max_files", "int", "1000", "no new recording once the directory holds this many files", &ServerConfig::recording_max_files, ToInt),
      Make("recording.max_replay_mb", "float", "256", "StartReplay refuses larger recordings (they are read on a loader thread)", &ServerConfig::recording_max_replay_mb, ToFloat),
      Make("demo.cache_dir", "string", "\"\"", "--demo: where the procedural model and avatar are generated (\"\" = ~/.cache/splatcast)", &ServerConfig::demo_cache_dir, kStr),
      Make("log.level", "string", "info", "debug, info, warn, error or off", &ServerConfig::log_level, kStr),
  };
  return table;
}

// Keys of list entries, as they appear in the docs.
const std::vector<ConfigKey>& ListKeys() {
  static const std::vector<ConfigKey> keys = {
      {"server.allowed_origins", "list of string", "[]", "browser Origins allowed to open a WebSocket, e.g. https://meet.example.com (empty = any; no Origin header = allowed)"},
      {"ingest.listeners[].name", "string", "(required)", "unique listener name (logs, metrics, rebinding)"},
      {"ingest.listeners[].protocol", "string", "facecap", "facecap, vmc, livelink or ifacialmocap"},
      {"ingest.listeners[].address", "string", "0.0.0.0", "local UDP address"},
      {"ingest.listeners[].port", "int", "9000", "UDP port (0 = any free port)"},
      {"ingest.listeners[].avatar", "string", "\"\"", "avatar fed by allowed senders"},
      {"ingest.listeners[].allowed_senders", "list of string", "[]", "who may feed `avatar` (empty = anyone): ip, ip:port or CIDR"},
      {"ingest.listeners[].senders[].sender", "string", "(required)", "a sender pattern bound to an avatar"},
      {"ingest.listeners[].senders[].avatar", "string", "(required)", "the avatar that sender drives"},
      {"rooms[].id", "string", "(required)", "room name clients join"},
      {"rooms[].token", "string", "\"\"", "static token JoinRoom may carry (\"\" and no key = open)"},
      {"rooms[].token_key_file", "string", "\"\"", "HMAC key whose signed tokens open this room (\"\" = server.token_key_file)"},
      {"rooms[].voice", "bool", "true", "participants may talk (SendAudio is forwarded to the room)"},
      {"rooms[].avatars[].id", "string", "(required)", "avatar id, unique in the process"},
      {"rooms[].avatars[].name", "string", "= id", "display name"},
      {"rooms[].avatars[].source", "string", "synthetic", "synthetic (test pattern) or avatar (Gaussian avatar)"},
      {"rooms[].avatars[].avatar_dir", "string", "\"\"", "source avatar: GaussianAvatars directory"},
      {"rooms[].avatars[].model", "string", "\"\"", "source avatar: FLAME model .npz"},
      {"rooms[].avatars[].mapper", "string", "\"\"", "source avatar: mapper model (\"\" = built-in default)"},
      {"rooms[].avatars[].idle", "string", "\"\"", "recording looped while no phone drives the avatar (\"builtin\" = generated idle motion)"},
      {"rooms[].avatars[].camera_distance", "float", "0", "default orbit distance in metres (0 = source default)"},
      {"rooms[].avatars[].background", "string", "\"\"", "colour behind a Gaussian avatar, #rrggbb (e.g. #00ff00 for a chroma key in OBS; \"\" = white)"},
  };
  return keys;
}

std::string Str(const YAML::Node& n) { return n.IsScalar() ? n.as<std::string>() : std::string(); }

Status ParseListener(const YAML::Node& n, const std::string& where, ListenerConfig* out) {
  if (!n.IsMap()) return Unexpected(Bad("", where, "expected a map"));
  for (auto it = n.begin(); it != n.end(); ++it) {
    std::string k = it->first.as<std::string>();
    YAML::Node v = it->second;  // a copy: it-> yields a temporary proxy
    if (k == "name") out->name = Str(v);
    else if (k == "protocol") out->protocol = Str(v);
    else if (k == "address") out->address = Str(v);
    else if (k == "port") {
      auto p = ToInt(Str(v));
      if (!p) return Unexpected(Bad("", where + ".port", p.error().message));
      out->port = *p;
    } else if (k == "avatar") out->avatar = Str(v);
    else if (k == "allowed_senders") {
      if (!v.IsSequence()) return Unexpected(Bad("", where + ".allowed_senders", "expected a list"));
      for (const auto& s : v) out->allowed_senders.push_back(Str(s));
    } else if (k == "senders") {
      if (!v.IsSequence()) return Unexpected(Bad("", where + ".senders", "expected a list"));
      for (size_t i = 0; i < v.size(); ++i) {
        SenderConfig sc;
        for (auto jt = v[i].begin(); jt != v[i].end(); ++jt) {
          std::string sk = jt->first.as<std::string>();
          if (sk == "sender") sc.sender = Str(jt->second);
          else if (sk == "avatar") sc.avatar = Str(jt->second);
          else return Unexpected(Bad("", where + ".senders[" + std::to_string(i) + "]", "unknown key '" + sk + "'"));
        }
        out->senders.push_back(sc);
      }
    } else {
      return Unexpected(Bad("", where, "unknown key '" + k + "'"));
    }
  }
  return Ok();
}

Status ParseAvatar(const YAML::Node& n, const std::string& where, AvatarConfig* out) {
  if (!n.IsMap()) return Unexpected(Bad("", where, "expected a map"));
  for (auto it = n.begin(); it != n.end(); ++it) {
    std::string k = it->first.as<std::string>();
    std::string v = Str(it->second);
    if (k == "id") out->id = v;
    else if (k == "name") out->name = v;
    else if (k == "source") out->source = v;
    else if (k == "avatar_dir") out->avatar_dir = v;
    else if (k == "model") out->model = v;
    else if (k == "mapper") out->mapper = v;
    else if (k == "idle") out->idle = v;
    else if (k == "background") {
      if (!v.empty() && !ParseHexColour(v)) {
        return Unexpected(Bad("", where + ".background", "'" + v + "' is not a colour like #00ff00"));
      }
      out->background = v;
    } else if (k == "camera_distance") {
      auto f = ToFloat(v);
      if (!f) return Unexpected(Bad("", where + ".camera_distance", f.error().message));
      out->camera_distance = *f;
    } else {
      return Unexpected(Bad("", where, "unknown key '" + k + "'"));
    }
  }
  if (out->name.empty()) out->name = out->id;
  return Ok();
}

Status ParseRoom(const YAML::Node& n, const std::string& where, RoomConfig* out) {
  if (!n.IsMap()) return Unexpected(Bad("", where, "expected a map"));
  for (auto it = n.begin(); it != n.end(); ++it) {
    std::string k = it->first.as<std::string>();
    if (k == "id") out->id = Str(it->second);
    else if (k == "token") out->token = Str(it->second);
    else if (k == "token_key_file") out->token_key_file = Str(it->second);
    else if (k == "voice") {
      auto b = ToBool(Str(it->second));
      if (!b) return Unexpected(Bad("", where + ".voice", b.error().message));
      out->voice = *b;
    }
    else if (k == "avatars") {
      if (!it->second.IsSequence()) return Unexpected(Bad("", where + ".avatars", "expected a list"));
      for (size_t i = 0; i < it->second.size(); ++i) {
        AvatarConfig a;
        SPLATCAST_RETURN_IF_ERROR(ParseAvatar(it->second[i], where + ".avatars[" + std::to_string(i) + "]", &a));
        out->avatars.push_back(a);
      }
    } else {
      return Unexpected(Bad("", where, "unknown key '" + k + "'"));
    }
  }
  return Ok();
}

// A list from the command line: "[]", "a,b" or "[a, b]".
std::vector<std::string> SplitList(std::string v) {
  if (v.size() >= 2 && v.front() == '[' && v.back() == ']') v = v.substr(1, v.size() - 2);
  std::vector<std::string> out;
  size_t start = 0;
  while (start <= v.size()) {
    size_t comma = v.find(',', start);
    std::string item = v.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    item.erase(0, item.find_first_not_of(' '));
    item.erase(item.find_last_not_of(' ') + 1);
    if (!item.empty()) out.push_back(item);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

Status ApplyScalar(ServerConfig* c, const std::string& key, const std::string& value) {
  if (key == "server.allowed_origins") {  // the one list that --set may replace
    c->allowed_origins = SplitList(value);
    return Ok();
  }
  for (const auto& s : Scalars()) {
    if (s.doc.key == key) {
      auto st = s.set(*c, value);
      if (!st) return Unexpected(Bad("", key, st.error().message));
      return Ok();
    }
  }
  return Unexpected(ErrorCode::kInvalidArgument, "unknown key '" + key + "'");
}

}  // namespace

const std::vector<ConfigKey>& ConfigKeys() {
  static const std::vector<ConfigKey> keys = [] {
    std::vector<ConfigKey> k;
    for (const auto& s : Scalars()) k.push_back(s.doc);
    for (const auto& l : ListKeys()) k.push_back(l);
    return k;
  }();
  return keys;
}

Status ServerConfig::Validate() const {
  auto bad = [](const std::string& key, const std::string& m) { return Unexpected(ErrorCode::kInvalidArgument, key + ": " + m); };
  if (port < 0 || port > 65535) return bad("server.port", "outside 0..65535");
  if (tls_cert.empty() != tls_key.empty()) return bad("server.tls_cert", "tls_cert and tls_key go together");
  if (fps < 1 || fps > 120) return bad("render.fps", "outside 1..120");
  if (width < 16 || height < 16 || width > 4096 || height > 4096 || width % 2 || height % 2) {
    return bad("render.width", "width and height must be even, 16..4096");
  }
  if (jpeg_quality < 1 || jpeg_quality > 100) return bad("encode.jpeg_quality", "outside 1..100");
  if (bitrate_kbps < 50) return bad("encode.bitrate_kbps", "below 50");
  if (recording_flush_frames < 1) return bad("recording.flush_frames", "below 1");
  if (recording_max_mb <= 0) return bad("recording.max_mb", "must be above 0");
  if (recording_max_files < 1) return bad("recording.max_files", "below 1");
  if (render_backend != "auto" && render_backend != "gl" && render_backend != "cpu") {
    return bad("render.backend", "'" + render_backend + "' is not auto, gl or cpu");
  }
  if (max_active_rooms < 0) return bad("server.max_active_rooms", "below 0");
  if (!(ready_below > 0 && ready_below <= 1)) return bad("server.ready_below", "outside (0, 1]");
  if (drain_timeout_s < 0 || drain_timeout_s > 3600) return bad("server.drain_timeout_s", "outside 0..3600");
  if (join_timeout_s < 1 || join_timeout_s > 3600) return bad("server.join_timeout_s", "outside 1..3600");
  if (max_connections_per_ip < 0) return bad("server.max_connections_per_ip", "below 0");
  if (room_state_interval_ms < 0 || room_state_interval_ms > 10000) return bad("server.room_state_interval_ms", "outside 0..10000");
  if (advertise_host.size() > 253 ||
      std::any_of(advertise_host.begin(), advertise_host.end(), [](char ch) { return ch <= ' ' || ch == '/' || ch == 127; })) {
    return bad("server.advertise_host", "'" + advertise_host + "' is not a host name or address");
  }
  for (const auto& o : allowed_origins) {
    const size_t scheme = o.rfind("https://", 0) == 0 ? 8 : o.rfind("http://", 0) == 0 ? 7 : 0;
    if (!scheme || o.size() == scheme || o.find('/', scheme) != std::string::npos) {
      return bad("server.allowed_origins", "'" + o + "' is not an origin like https://host[:port] (no path, no trailing /)");
    }
  }
  for (auto [name, rate, burst] : {std::tuple{"messages", rate_messages_per_s, rate_messages_burst},
                                   {"state", rate_state_per_s, rate_state_burst},
                                   {"manual", rate_manual_per_s, rate_manual_burst},
                                   {"keyframe", rate_keyframe_per_s, rate_keyframe_burst},
                                   {"ping", rate_ping_per_s, rate_ping_burst},
                                   {"audio", rate_audio_per_s, rate_audio_burst},
                                   {"abuse", rate_abuse_per_s, rate_abuse_burst}}) {
    const rooms::RateLimit limit{rate, burst};
    SPLATCAST_RETURN_IF_ERROR(limit.Validate(std::string("limits.") + name + "_per_s/_burst"));
  }
  if (!(recording_max_replay_mb > 0)) return bad("recording.max_replay_mb", "must be above 0");
  if (rooms.empty()) return bad("rooms", "no room configured");
  std::set<std::string> room_ids, avatar_ids, listener_names;
  for (size_t r = 0; r < rooms.size(); ++r) {
    std::string where = "rooms[" + std::to_string(r) + "]";
    if (rooms[r].id.empty()) return bad(where + ".id", "missing");
    if (!room_ids.insert(rooms[r].id).second) return bad(where + ".id", "duplicate room '" + rooms[r].id + "'");
    if (!rooms[r].token.empty() && rooms[r].token.size() < kMinRoomTokenLength) {
      return bad(where + ".token", "shorter than " + std::to_string(kMinRoomTokenLength) +
                                       " characters: a static room token must not be guessable (or use token_key_file)");
    }
    for (size_t a = 0; a < rooms[r].avatars.size(); ++a) {
      const auto& av = rooms[r].avatars[a];
      std::string aw = where + ".avatars[" + std::to_string(a) + "]";
      if (av.id.empty()) return bad(aw + ".id", "missing");
      // Avatar ids name recording files: they can never leave recording.dir.
      if (av.id.size() > 64 || av.id[0] == '.' ||
          av.id.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_.-") != std::string::npos) {
        return bad(aw + ".id", "'" + av.id + "': use at most 64 of A-Z a-z 0-9 _ . - (not starting with '.')");
      }
      if (!avatar_ids.insert(av.id).second) return bad(aw + ".id", "duplicate avatar '" + av.id + "'");
      if (av.source != "synthetic" && av.source != "avatar") return bad(aw + ".source", "'" + av.source + "' is not synthetic or avatar");
    }
  }
  for (size_t i = 0; i < listeners.size(); ++i) {
    const auto& l = listeners[i];
    std::string where = "ingest.listeners[" + std::to_string(i) + "]";
    if (l.name.empty()) return bad(where + ".name", "missing");
    if (!listener_names.insert(l.name).second) return bad(where + ".name", "duplicate listener '" + l.name + "'");
    if (l.port < 0 || l.port > 65535) return bad(where + ".port", "outside 0..65535");
    if (!l.avatar.empty() && !avatar_ids.count(l.avatar)) return bad(where + ".avatar", "unknown avatar '" + l.avatar + "'");
    for (const auto& s : l.senders) {
      if (!avatar_ids.count(s.avatar)) return bad(where + ".senders", "unknown avatar '" + s.avatar + "'");
    }
  }
  return Ok();
}

Result<ServerConfig> ParseConfig(std::string_view yaml, const std::string& source) {
  ServerConfig c;
  try {
    YAML::Node root = YAML::Load(std::string(yaml));
    if (root.IsNull()) return Unexpected(ErrorCode::kParse, source + ": empty configuration");
    if (!root.IsMap()) return Unexpected(ErrorCode::kParse, source + ": top level must be a map");
    for (auto it = root.begin(); it != root.end(); ++it) {
      std::string section = it->first.as<std::string>();
      YAML::Node v = it->second;  // a copy: it-> yields a temporary proxy
      if (section == "rooms") {
        if (!v.IsSequence()) return Unexpected(Bad(source, "rooms", "expected a list"));
        for (size_t i = 0; i < v.size(); ++i) {
          RoomConfig r;
          auto st = ParseRoom(v[i], "rooms[" + std::to_string(i) + "]", &r);
          if (!st) return Unexpected(st.error().WithContext(source));
          c.rooms.push_back(r);
        }
        continue;
      }
      if (!v.IsMap()) return Unexpected(Bad(source, section, "expected a map"));
      for (auto jt = v.begin(); jt != v.end(); ++jt) {
        std::string key = section + "." + jt->first.as<std::string>();
        if (key == "ingest.listeners") {
          if (!jt->second.IsSequence()) return Unexpected(Bad(source, key, "expected a list"));
          for (size_t i = 0; i < jt->second.size(); ++i) {
            ListenerConfig l;
            auto st = ParseListener(jt->second[i], key + "[" + std::to_string(i) + "]", &l);
            if (!st) return Unexpected(st.error().WithContext(source));
            c.listeners.push_back(l);
          }
          continue;
        }
        if (key == "server.allowed_origins") {
          if (!jt->second.IsSequence()) return Unexpected(Bad(source, key, "expected a list"));
          for (const auto& o : jt->second) c.allowed_origins.push_back(Str(o));
          continue;
        }
        if (!jt->second.IsScalar()) return Unexpected(Bad(source, key, "expected a single value"));
        auto st = ApplyScalar(&c, key, jt->second.as<std::string>());
        if (!st) return Unexpected(st.error().WithContext(source));
      }
    }
  } catch (const YAML::Exception& e) {
    return Unexpected(ErrorCode::kParse, source + ": " + e.what());
  }
  return c;
}

Result<ServerConfig> LoadConfig(const std::string& path) {
  auto text = core::ReadFileText(path);
  if (!text) return Unexpected(text.error());
  return ParseConfig(*text, path);
}

Status ApplyOverride(ServerConfig* config, std::string_view assignment) {
  auto eq = assignment.find('=');
  if (eq == std::string_view::npos) {
    return Unexpected(ErrorCode::kInvalidArgument, "--set '" + std::string(assignment) + "': expected key=value");
  }
  auto st = ApplyScalar(config, std::string(assignment.substr(0, eq)), std::string(assignment.substr(eq + 1)));
  if (!st) return Unexpected(st.error().WithContext("--set"));
  return Ok();
}

bool OnlyReloadableChanged(ServerConfig a, ServerConfig b) {
  for (ServerConfig* c : {&a, &b}) {
    c->token_key_file.clear();
    c->admin_token_file.clear();
    c->log_level.clear();
    for (auto& r : c->rooms) {
      r.token.clear();
      r.token_key_file.clear();
      for (auto& av : r.avatars) av.avatar_dir = av.model = av.mapper = av.background = "";
    }
    for (auto& l : c->listeners) {
      l.avatar.clear();
      l.allowed_senders.clear();
      l.senders.clear();
    }
  }
  return a == b;
}

ServerConfig DemoConfig() {
  ServerConfig c;
  RoomConfig room;
  room.id = "demo";
  AvatarConfig a;
  a.id = "demo";
  a.name = "Demo head";
  a.source = "avatar";
  a.idle = "builtin";
  room.avatars.push_back(a);
  c.rooms.push_back(room);
  const char* protocols[] = {"facecap", "vmc", "livelink", "ifacialmocap"};
  const int ports[] = {9000, 39539, 11111, 49983};
  for (int i = 0; i < 4; ++i) {
    ListenerConfig l;
    l.name = protocols[i];
    l.protocol = protocols[i];
    l.port = ports[i];
    l.avatar = "demo";
    c.listeners.push_back(l);
  }
  return c;
}

std::string Describe(const ServerConfig& c) {
  std::string out = "server: " + c.bind + ":" + std::to_string(c.port) + (c.tls_cert.empty() ? "" : " tls") +
                    ", render " + std::to_string(c.width) + "x" + std::to_string(c.height) + "@" +
                    std::to_string(c.fps) + (c.smoothing ? " smoothed" : "") + ", h264 " +
                    std::to_string(c.bitrate_kbps) + " kbps" + (c.jpeg ? " + jpeg" : "") + "; rooms:";
  for (const auto& r : c.rooms) {
    out += " " + r.id + (r.token.empty() ? "" : "(token ***)") + "[";
    for (size_t i = 0; i < r.avatars.size(); ++i) out += (i ? "," : "") + r.avatars[i].id + ":" + r.avatars[i].source;
    out += "]";
  }
  out += "; ingest:";
  for (const auto& l : c.listeners) out += " " + l.name + "(" + l.protocol + " udp/" + std::to_string(l.port) + "->" + (l.avatar.empty() ? "-" : l.avatar) + ")";
  return out;
}

std::optional<std::array<float, 3>> ParseHexColour(std::string_view text) {
  if (!text.empty() && text[0] == '#') text.remove_prefix(1);
  if (text.size() != 6) return std::nullopt;
  std::array<float, 3> rgb{};
  for (int i = 0; i < 3; ++i) {
    unsigned v = 0;
    auto [end, ec] = std::from_chars(text.data() + 2 * i, text.data() + 2 * i + 2, v, 16);
    if (ec != std::errc() || end != text.data() + 2 * i + 2) return std::nullopt;
    rgb[size_t(i)] = float(v) / 255.f;
  }
  return rgb;
}

}  // namespace splatcast::server
