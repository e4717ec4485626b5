// splatcastd configuration: one YAML file plus command-line overrides. Every key is listed in
// ConfigKeys() (and documented in docs/configuration.md; a test keeps the two in step).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <splatcast/core/result.h>

namespace splatcast::server {

struct AvatarConfig {
  std::string id;             // unique in the process
  std::string name;           // display name
  std::string source = "synthetic";  // "synthetic" (test pattern) or "avatar" (Gaussian avatar)
  std::string avatar_dir;     // source "avatar": GaussianAvatars directory
  std::string model;          // source "avatar": FLAME model (.npz)
  std::string mapper;         // source "avatar": mapper model file ("" = default prior)
  std::string idle;           // recording replayed in a loop while no phone drives the avatar
  float camera_distance = 0;  // default orbit distance, metres (0 = source default)
  std::string background;     // "#rrggbb" behind a Gaussian avatar ("" = the renderer's white)
  bool operator==(const AvatarConfig&) const = default;
};

struct RoomConfig {
  std::string id;
  std::string token;           // static token ("" = none)
  std::string token_key_file;  // HMAC key for signed join tokens ("" = server.token_key_file)
  bool voice = true;           // participants may send audio
  std::vector<AvatarConfig> avatars;
  bool operator==(const RoomConfig&) const = default;
};

struct SenderConfig {
  std::string sender;
  std::string avatar;
  bool operator==(const SenderConfig&) const = default;
};

struct ListenerConfig {
  std::string name;
  std::string protocol = "facecap";  // facecap, vmc, livelink, ifacialmocap
  std::string address = "0.0.0.0";
  int port = 9000;
  std::string avatar;
  std::vector<std::string> allowed_senders;
  std::vector<SenderConfig> senders;
  bool operator==(const ListenerConfig&) const = default;
};

struct ServerConfig {
  // server.*
  std::string bind = "0.0.0.0";
  int port = 8080;
  std::string static_dir = "client_web/dist";
  std::string tls_cert;
  std::string tls_key;
  int max_message_bytes = 65536;
  int max_sessions = 1000;
  int stall_timeout_ms = 3000;
  int max_queue_bytes = 2 * 1024 * 1024;
  int max_queued_frames = 6;
  int send_buffer_bytes = 256 * 1024;
  int stats_interval_s = 10;
  int client_stats_interval_s = 2;
  int max_protocol_errors = 20;
  int max_active_rooms = 0;
  float ready_below = 0.9f;
  int drain_timeout_s = 20;
  std::string token_key_file;    // "" = $SPLATCAST_TOKEN_KEY_FILE, if set
  std::string admin_token_file;  // "" = $SPLATCAST_ADMIN_TOKEN_FILE, if set
  int join_timeout_s = 10;
  int max_connections_per_ip = 200;
  std::vector<std::string> allowed_origins;  // empty = any Origin
  int room_state_interval_ms = 100;
  std::string advertise_host;  // "" = listener bind addresses / this machine's addresses
  // limits.*: per-session token buckets (rooms::Limits)
  float rate_messages_per_s = 1000, rate_messages_burst = 2000;
  float rate_state_per_s = 60, rate_state_burst = 120;
  float rate_manual_per_s = 90, rate_manual_burst = 180;
  float rate_keyframe_per_s = 4, rate_keyframe_burst = 8;
  float rate_ping_per_s = 10, rate_ping_burst = 20;
  float rate_audio_per_s = 60, rate_audio_burst = 100;
  float rate_abuse_per_s = 60, rate_abuse_burst = 500;
  // render.*
  int fps = 30;
  int width = 512;
  int height = 512;
  bool smoothing = false;
  float smoothing_min_cutoff = 1.0f;
  float smoothing_beta = 0.3f;
  int render_threads = 0;
  std::string render_backend = "auto";
  // encode.*
  int bitrate_kbps = 2500;
  float vbv_frames = 1.5f;
  int min_idr_interval_ms = 250;
  bool jpeg = true;
  int jpeg_quality = 75;
  int encode_threads = 1;
  // recording.*
  bool recording_enabled = true;
  std::string recording_dir = "recordings";
  int recording_flush_frames = 30;
  float recording_max_mb = 1024;  // the recording directory's size limit
  int recording_max_files = 1000;
  float recording_max_replay_mb = 256;
  // demo.*
  std::string demo_cache_dir = "";  // "" = $XDG_CACHE_HOME/splatcast or ~/.cache/splatcast
  // ingest.*
  std::vector<ListenerConfig> listeners;
  // rooms
  std::vector<RoomConfig> rooms;
  // log.*
  std::string log_level = "info";

  Status Validate() const;
  bool operator==(const ServerConfig&) const = default;
};

// "#00ff00" or "00ff00" -> {0, 1, 0}; nullopt when it is not six hex digits.
std::optional<std::array<float, 3>> ParseHexColour(std::string_view text);

// Static room tokens shorter than this are refused (a guessable token opens the room).
inline constexpr size_t kMinRoomTokenLength = 12;

// One documented key: "server.port", its type and default as written in the docs.
struct ConfigKey {
  std::string_view key;
  std::string_view type;
  std::string_view default_value;
  std::string_view help;
};
const std::vector<ConfigKey>& ConfigKeys();

// Parses YAML text; unknown keys are errors ("config.yaml: unknown key 'server.prot'").
Result<ServerConfig> ParseConfig(std::string_view yaml, const std::string& source);
Result<ServerConfig> LoadConfig(const std::string& path);
// Applies "key=value" overrides (same keys as the file, scalar keys only).
Status ApplyOverride(ServerConfig* config, std::string_view assignment);
// Whether `a` and `b` differ only in what SIGHUP applies: avatar files, mappers, tokens, keys,
// log level and mocap bindings.
bool OnlyReloadableChanged(ServerConfig a, ServerConfig b);
// The built-in demo: one room "demo", one avatar "demo", a listener per protocol.
ServerConfig DemoConfig();
// The effective configuration as YAML, tokens and key paths redacted.
std::string Describe(const ServerConfig& config);

}  // namespace splatcast::server
