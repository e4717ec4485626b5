// The WebSocket + HTTP server (libwebsockets 4.1, which stays private to this module).
//
// Threads: ONE lws service thread owns every socket. Other threads only call the thread-safe
// methods below, which push into per-session queues under a mutex and wake the service thread
// with lws_cancel_service() (the only lws call that is safe from another thread).
//
// Outbound policy per session (reference/streaming.md §2.3, §3.4):
//  * control messages (stream_id 0) are never dropped; a session that lets too many pile up is
//    closed;
//  * video messages are bounded per session in bytes and per stream in frames; when a stream
//    overflows, its queued frames are dropped and the stream resumes at the next keyframe
//    (Handler::OnKeyframeNeeded asks the producer for one);
//  * a session with queued data that makes no progress for stall_timeout_ms is dropped;
//  * every message is sent as WebSocket fragments of at most fragment_bytes, one per WRITEABLE
//    callback, so a large IDR never blocks the loop and one slow client never delays another.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <splatcast/core/result.h>

namespace splatcast::transport {

using SessionId = uint64_t;

// One complete outbound WebSocket binary message, shared (never copied) between sessions.
struct OutMessage {
  std::vector<uint8_t> bytes;
  uint32_t stream_id = 0;  // 0: control (or audio) message; otherwise a video frame of that stream
  bool keyframe = false;   // video: a lagging session may resume here
  bool audio = false;      // a voice packet: its own small queue, oldest dropped, sent before video
};
using OutMessagePtr = std::shared_ptr<const OutMessage>;

struct HttpResponse {
  int status = 200;
  std::string content_type = "text/plain; charset=utf-8";
  std::string body;
};

// Callbacks from the server. All but OnKeyframeNeeded run on the service thread and must not
// block; they may call the server's thread-safe methods.
class Handler {
 public:
  virtual ~Handler() = default;
  virtual void OnOpen(SessionId id, const std::string& peer) = 0;
  // One complete client message (reassembled from fragments). `binary` is false for text frames.
  virtual void OnMessage(SessionId id, std::span<const uint8_t> data, bool binary) = 0;
  virtual void OnClose(SessionId id) = 0;
  // A stream was cut back to its next keyframe for some session. Called from the thread that
  // called Send*, without the server's lock held.
  virtual void OnKeyframeNeeded(uint32_t stream_id) = 0;
  // GET (or HEAD) on one of ServerOptions::dynamic_paths; nullopt gives 404.
  virtual std::optional<HttpResponse> OnHttpGet(const std::string& path) = 0;
};

// HTTP: GET and HEAD only (anything else: 405, then the connection closes), correct on
// keep-alive and pipelined connections and over HTTP/2. Files come from static_dir, streamed in
// pieces; "/" and directories serve their index.html. A path with a backslash, a control byte
// or a "." / ".." segment gets 400 (lws itself folds "/../" into the root before we see it,
// answers 403 to a path not starting with '/' and drops a connection whose path holds %00); a
// missing or hidden (dot) file gets 404, a symlink out of static_dir 403.
struct ServerOptions {
  std::string bind_address = "0.0.0.0";  // an IP address or interface name
  int port = 8080;                        // 0 = any free port (see WebSocketServer::port())
  std::string static_dir;                 // served at "/"; empty or without index.html: a placeholder page
  std::string tls_cert_path;              // both set: HTTPS/WSS only
  std::string tls_key_path;
  std::vector<std::string> dynamic_paths = {"/healthz", "/readyz", "/metrics"};
  size_t max_message_bytes = 64 * 1024;   // larger client messages close with 1009
  size_t fragment_bytes = 32 * 1024;      // outbound WebSocket fragment size
  size_t max_queue_bytes = 2 * 1024 * 1024;  // per session, queued video not yet started
  int max_queued_frames = 6;              // per session and stream
  int max_queued_control = 512;           // per session
  int max_queued_audio = 25;              // per session: voice packets (0.5 s of 20 ms frames)
  int stall_timeout_ms = 3000;            // queued data but no progress for this long: drop
  // SO_SNDBUF of each WebSocket: a small kernel buffer keeps the bounded per-session queue (not
  // megabytes of stale video in the kernel) in charge of a slow client's lag. 0 = kernel default.
  int socket_send_buffer_bytes = 256 * 1024;
  int max_sessions = 1000;
  // WebSocket sessions from one peer IP address beyond this many are refused at the handshake
  // (HTTP 429). 0 = no cap.
  int max_sessions_per_ip = 200;
  // Empty: any origin. Otherwise a WebSocket upgrade's Origin header must equal one of these
  // exactly ("https://meet.example.com": scheme://host[:port], no path or trailing '/'), or the
  // upgrade is refused (HTTP 403). An upgrade without an Origin header (not a browser) is allowed.
  std::vector<std::string> allowed_origins;
  int idle_ping_s = 10;                   // ping an idle connection after this many seconds

  Status Validate() const;
};

struct ServerCounters {
  uint64_t sessions_open = 0;
  uint64_t sessions_total = 0;
  uint64_t sessions_rejected = 0;      // over max_sessions, or after StopAccepting()
  uint64_t sessions_rejected_per_ip = 0;  // over max_sessions_per_ip
  uint64_t sessions_rejected_origin = 0;  // Origin not in allowed_origins
  uint64_t sessions_dropped_stalled = 0;
  uint64_t sessions_dropped_control_overflow = 0;
  uint64_t messages_in = 0;
  uint64_t bytes_in = 0;
  uint64_t oversized_messages = 0;     // closed with 1009
  uint64_t messages_out = 0;
  uint64_t bytes_out = 0;
  uint64_t video_frames_out = 0;
  uint64_t video_frames_dropped = 0;   // lag: skipped to the next keyframe
  uint64_t audio_packets_out = 0;
  uint64_t audio_packets_dropped = 0;  // the oldest of a full audio queue
  uint64_t http_requests = 0;
  uint64_t http_errors = 0;            // answered 4xx: bad path or method, not found, forbidden
  uint64_t queued_bytes = 0;           // sum over sessions now
  uint64_t max_session_queue_bytes = 0;  // the deepest session queue now
};

struct SessionStats {
  uint64_t messages_sent = 0;
  uint64_t video_frames_sent = 0;
  uint64_t video_frames_dropped = 0;
  uint64_t bytes_sent = 0;
  uint64_t queue_bytes = 0;
};

class WebSocketServer {
 public:
  // Binds and starts the service thread. `handler` must outlive the server.
  static Result<std::unique_ptr<WebSocketServer>> Start(const ServerOptions& options, Handler* handler);
  virtual ~WebSocketServer() = default;  // stops: closes every session, joins the thread

  virtual int port() const = 0;  // the bound port (useful with port 0)
  virtual bool tls() const = 0;

  // Thread-safe. Unknown sessions are ignored.
  virtual void Send(SessionId id, OutMessagePtr message) = 0;
  virtual void SendToMany(std::span<const SessionId> ids, OutMessagePtr message) = 0;
  // Drops queued frames of the stream and makes the session wait for its next keyframe
  // (use on subscribe and unsubscribe).
  virtual void ResetStream(SessionId id, uint32_t stream_id) = 0;
  // Closes after the queued control messages are sent (code 1000..4999).
  virtual void Close(SessionId id, uint16_t code, const std::string& reason) = 0;
  // Draining: new WebSocket connections are refused (1001 going away) from now on; HTTP
  // (health, metrics) keeps working.
  virtual void StopAccepting() = 0;

  virtual ServerCounters Counters() const = 0;
  virtual std::optional<SessionStats> Stats(SessionId id) const = 0;
};

// Routes lws logs into ours (idempotent).
void RouteLwsLogs();

}  // namespace splatcast::transport
