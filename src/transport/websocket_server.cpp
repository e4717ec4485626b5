#include <splatcast/transport/websocket_server.h>

#include <libwebsockets.h>
#include <strings.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <deque>
#include <filesystem>
#include <mutex>
#include <thread>
#include <unordered_map>

#include <splatcast/core/log.h>

#include "http_static.h"

namespace splatcast::transport {

namespace {

// scheme://host[:port] as a browser sends it in Origin: lowercase-insensitive scheme http or
// https, a non-empty host of printable characters without '/', '?', '#', '@' or spaces.
bool IsValidOrigin(std::string_view origin) {
  size_t sep = origin.find("://");
  if (sep == std::string_view::npos) return false;
  std::string scheme(origin.substr(0, sep));
  std::transform(scheme.begin(), scheme.end(), scheme.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (scheme != "http" && scheme != "https") return false;
  std::string_view host = origin.substr(sep + 3);
  if (host.empty() || host.size() > 253 + 6) return false;
  for (char c : host) {
    auto u = static_cast<unsigned char>(c);
    if (u <= 0x20 || u >= 0x7f || c == '/' || c == '?' || c == '#' || c == '@' || c == '\\') return false;
  }
  return host.front() != ':' && host.back() != ':';
}

}  // namespace

Status ServerOptions::Validate() const {
  auto bad = [](const std::string& m) { return Unexpected(ErrorCode::kInvalidArgument, "server: " + m); };
  if (port < 0 || port > 65535) return bad("port " + std::to_string(port) + " outside 0..65535");
  if (tls_cert_path.empty() != tls_key_path.empty()) return bad("tls needs both cert and key");
  if (max_message_bytes < 64 || max_message_bytes > (64u << 20)) return bad("max_message_bytes outside 64..64 MiB");
  if (fragment_bytes < 1024 || fragment_bytes > (1u << 20)) return bad("fragment_bytes outside 1 KiB..1 MiB");
  if (max_queue_bytes < 64 * 1024) return bad("max_queue_bytes below 64 KiB");
  if (max_queued_frames < 1) return bad("max_queued_frames below 1");
  if (max_queued_control < 8) return bad("max_queued_control below 8");
  if (max_queued_audio < 1) return bad("max_queued_audio below 1");
  if (stall_timeout_ms < 100) return bad("stall_timeout_ms below 100");
  if (socket_send_buffer_bytes != 0 && (socket_send_buffer_bytes < 4096 || socket_send_buffer_bytes > (64 << 20))) {
    return bad("socket_send_buffer_bytes outside 4 KiB..64 MiB (or 0)");
  }
  if (max_sessions < 1) return bad("max_sessions below 1");
  if (max_sessions_per_ip < 0) return bad("max_sessions_per_ip below 0 (0 = no cap)");
  for (const std::string& origin : allowed_origins) {
    if (!IsValidOrigin(origin)) {
      return bad("allowed_origins: '" + origin +
                 "' is not an origin like https://meet.example.com (scheme://host[:port], no path)");
    }
  }
  if (idle_ping_s < 1 || idle_ping_s > 3600) return bad("idle_ping_s outside 1..3600");
  return Ok();
}

namespace {

int64_t NowUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

void LwsEmit(int level, const char* line) {
  std::string msg(line);
  while (!msg.empty() && (msg.back() == '\n' || msg.back() == '\r')) msg.pop_back();
  // lws warns once per upgrade we refuse; RefusalLog reports those as an aggregate instead.
  if (msg.find("User code denied connection") != std::string::npos) level = LLL_INFO;
  if (level & LLL_ERR) {
    SPLATCAST_LOG_ERROR("lws", "{}", msg);
  } else if (level & LLL_WARN) {
    SPLATCAST_LOG_WARN("lws", "{}", msg);
  } else {
    SPLATCAST_LOG_DEBUG("lws", "{}", msg);
  }
}

constexpr char kPlaceholderPage[] =
    "<!doctype html><html><head><meta charset=\"utf-8\"><title>splatcast</title></head><body>"
    "<h1>splatcast</h1><p>The server is running, but the web client is not built "
    "(<code>client_web/dist</code> is missing). Build it, or connect a WebSocket client to "
    "this address with the <code>splatcast.v1</code> protocol (see docs/protocol.md).</p>"
    "<p><a href=\"/metrics\">/metrics</a> &middot; <a href=\"/healthz\">/healthz</a></p>"
    "</body></html>\n";

struct StreamQueueState {
  bool gated = false;  // waiting for a keyframe
  int queued = 0;      // frames of this stream in the queue (not yet started)
};

struct Session {
  SessionId id = 0;
  lws* wsi = nullptr;
  // Shared with producers (under mutex_).
  std::deque<OutMessagePtr> queue;
  std::deque<OutMessagePtr> audio;  // voice: never waits behind the queue above
  size_t queued_video_bytes = 0;
  size_t queued_bytes = 0;
  int queued_control = 0;
  std::unordered_map<uint32_t, StreamQueueState> streams;
  int64_t waiting_since_us = 0;  // when the session last made progress or became non-empty
  bool close_pending = false;
  bool killed = false;
  uint16_t close_code = 1000;
  std::string close_reason;
  SessionStats stats;
  std::string peer_ip;  // counted in sessions_per_ip_
  // Service thread only.
  OutMessagePtr current;
  size_t offset = 0;
  std::vector<uint8_t> rx;
  bool rx_binary = true;
};

struct PerSessionData {
  SessionId id;
};

// HTTP on one connection (service thread only).
//
// lws 4.1.6 hands over a request in LWS_CALLBACK_HTTP and then, if more bytes arrive before the
// transaction is completed (a pipelined request, or one a client sends early), it runs them
// through the header parser again. With the finished request still in the header table ("ah"),
// the parser swallows the new bytes, re-runs the previous request and stops the WRITEABLE
// callbacks (lib/roles/h1/ops-h1.c lws_read_h1, lib/roles/http/parsers.c WSI_PARSING_COMPLETE).
// So each request is copied out and the table detached at once (lws_http_headers_detach): the
// next request is then parsed into a fresh table and arrives as its own LWS_CALLBACK_HTTP, which
// is queued here and answered, in order, after the one in flight. The lws transaction is
// completed only when the queue is empty and nothing is buffered.
struct HttpRequest {
  enum Method { kGet, kHead, kOther } method = kGet;
  std::string path;
};

struct HttpTransfer {
  std::string head;         // status line and headers, not yet written ("" once written)
  std::string body;         // an answer built in memory, or
  StaticFile file;          // a file read from disk piece by piece (file.fd valid)
  uint64_t offset = 0;      // next byte of body / file to send
  uint64_t remaining = 0;   // body bytes still to send (0 for HEAD)
  bool close_after = false; // close once sent (a method we do not serve: its body is unread)
};

struct HttpConnection {
  std::deque<HttpRequest> queued;      // parsed, waiting for the answer in flight
  std::optional<HttpTransfer> current;  // the answer being written
  bool close_when_done = false;        // too many pipelined requests: answer these, then close
};

// Pipelined requests held per connection; more close the connection after the ones queued are
// answered (a pipelining client retries what was not answered, RFC 9112 9.3.2).
constexpr size_t kMaxQueuedHttpRequests = 32;
// The largest HTTP/2 DATA frame any peer accepts (the SETTINGS_MAX_FRAME_SIZE default).
constexpr uint64_t kH2FrameBytes = 16 * 1024;
// An HTTP answer that makes no progress for this long is dropped.
constexpr int kHttpStallTimeoutS = 10;
constexpr size_t kHttpChunkBytes = 64 * 1024;
constexpr int64_t kRefusalLogPeriodUs = 10'000'000;

// Untrusted text (an Origin header) made safe for one log line.
std::string Printable(std::string_view text) {
  std::string out;
  for (char c : text.substr(0, 96)) {
    auto u = static_cast<unsigned char>(c);
    out += (u < 0x20 || u >= 0x7f) ? '?' : c;
  }
  if (text.size() > 96) out += "...";
  return out;
}

// Refused WebSocket upgrades become one warning per ~10 s with the counts and the last example,
// never one line per connection (a flood would otherwise flood the log too). The first refusal
// after a quiet period is logged at once. Service thread only.
class RefusalLog {
 public:
  enum Reason { kPerIp = 0, kOrigin = 1 };

  void Note(Reason reason, std::string_view peer, std::string_view detail, int64_t now_us) {
    if (pending_[0] + pending_[1] == 0) since_us_ = now_us;
    ++pending_[reason];
    last_peer_[reason] = Printable(peer);
    last_detail_[reason] = Printable(detail);
    Flush(now_us);
  }

  void Flush(int64_t now_us) {
    uint64_t total = pending_[0] + pending_[1];
    if (total == 0 || (logged_ && now_us - last_log_us_ < kRefusalLogPeriodUs)) return;
    std::string what;
    if (pending_[kPerIp]) {
      what += std::to_string(pending_[kPerIp]) + " over max_sessions_per_ip (last from " +
              last_peer_[kPerIp] + ")";
    }
    if (pending_[kOrigin]) {
      if (!what.empty()) what += ", ";
      what += std::to_string(pending_[kOrigin]) + " with an Origin not in allowed_origins (last '" +
              last_detail_[kOrigin] + "' from " + last_peer_[kOrigin] + ")";
    }
    SPLATCAST_LOG_WARN("transport", "refused {} WebSocket upgrade(s) in the last {:.1f} s: {}", total,
                       double(now_us - since_us_) / 1e6, what);
    pending_ = {0, 0};
    logged_ = true;
    last_log_us_ = now_us;
  }

 private:
  std::array<uint64_t, 2> pending_{0, 0};
  std::array<std::string, 2> last_peer_;
  std::array<std::string, 2> last_detail_;
  int64_t since_us_ = 0;
  int64_t last_log_us_ = 0;
  bool logged_ = false;
};

std::string PeerIp(lws* wsi) {
  char peer[128] = {};
  lws_get_peer_simple(wsi, peer, sizeof(peer) - 1);
  return peer;
}

// pread until n bytes or failure (a file that shrank under us is a failure).
bool ReadFully(int fd, uint8_t* data, size_t n, uint64_t offset) {
  while (n > 0) {
    ssize_t got = ::pread(fd, data, n, off_t(offset));
    if (got < 0 && errno == EINTR) continue;
    if (got <= 0) return false;
    data += got;
    n -= size_t(got);
    offset += uint64_t(got);
  }
  return true;
}

class LwsServer final : public WebSocketServer {
 public:
  LwsServer(const ServerOptions& options, Handler* handler) : options_(options), handler_(handler) {}

  ~LwsServer() override {
    stopping_.store(true);
    {
      std::lock_guard lock(mutex_);
      if (context_) lws_cancel_service(context_);
    }
    if (watchdog_.joinable()) watchdog_.join();
    if (thread_.joinable()) thread_.join();
    lws_context* ctx;
    {
      std::lock_guard lock(mutex_);
      ctx = context_;
      context_ = nullptr;  // Send() no longer wakes a context being destroyed
    }
    if (ctx) lws_context_destroy(ctx);  // closes every session (OnClose runs here)
  }

  Status Init() {
    RouteLwsLogs();
    protocols_[0] = {"http", &LwsServer::HttpCallback, 0, 0, 0, nullptr, 0};
    protocols_[1] = {"splatcast.v1", &LwsServer::WsCallback, sizeof(PerSessionData),
                     options_.fragment_bytes, 0, nullptr, options_.fragment_bytes};
    protocols_[2] = {nullptr, nullptr, 0, 0, 0, nullptr, 0};

    // ONE callback mount for every path: static files, the placeholder page and the dynamic
    // endpoints are all answered by HttpCallback (lws 4.1's LWSMPRO_FILE mount mis-serves
    // reused connections: a second GET got headers and no body, a missing file no answer for
    // ~10 s, and a request pipelined behind it lost its body).
    // (No `protocol` on the mount: with one, lws 4.1.6 holds the connection in
    // LRS_DOING_TRANSACTION, where it leaves a pipelined request unread in the socket and its
    // service loop spins until the answer is out. See HttpConnection for how we keep
    // LRS_ESTABLISHED safe instead.)
    std::memset(&root_mount_, 0, sizeof(root_mount_));
    root_mount_.mountpoint = "/";
    root_mount_.mountpoint_len = 1;
    root_mount_.origin = "http";
    root_mount_.origin_protocol = LWSMPRO_CALLBACK;
    if (!options_.static_dir.empty()) {
      std::error_code ec;
      if (std::filesystem::is_regular_file(std::filesystem::path(options_.static_dir) / "index.html", ec)) {
        auto root = StaticRoot::Open(options_.static_dir);
        if (root) {
          static_root_.emplace(std::move(*root));
        } else {
          SPLATCAST_LOG_WARN("transport", "{}: serving a placeholder page", root.error().message);
        }
      } else {
        SPLATCAST_LOG_WARN("transport", "static_dir '{}' has no index.html: serving a placeholder page",
                           options_.static_dir);
      }
    }

    retry_ = {};
    retry_.secs_since_valid_ping = uint16_t(options_.idle_ping_s);
    retry_.secs_since_valid_hangup = uint16_t(options_.idle_ping_s * 2 + 5);

    pvo_default_ = {nullptr, nullptr, "default", "1"};
    pvo_ = {nullptr, &pvo_default_, "splatcast.v1", ""};

    lws_context_creation_info info;
    std::memset(&info, 0, sizeof(info));
    info.port = options_.port;
    info.iface = options_.bind_address.empty() ? nullptr : options_.bind_address.c_str();
    info.protocols = protocols_;
    info.mounts = &root_mount_;
    info.pvo = &pvo_;
    info.user = this;
    info.retry_and_idle_policy = &retry_;
    info.options = LWS_SERVER_OPTION_VALIDATE_UTF8 | LWS_SERVER_OPTION_DISABLE_IPV6;
    info.pt_serv_buf_size = 64 * 1024;
    info.timeout_secs = 10;
    if (!options_.tls_cert_path.empty()) {
      info.options |= LWS_SERVER_OPTION_DO_SSL_GLOBAL_INIT;
      info.ssl_cert_filepath = options_.tls_cert_path.c_str();
      info.ssl_private_key_filepath = options_.tls_key_path.c_str();
    }
    context_ = lws_create_context(&info);
    if (!context_) {
      return Unexpected(ErrorCode::kUnavailable,
                        "server: cannot listen on " + options_.bind_address + ":" +
                            std::to_string(options_.port) +
                            (options_.tls_cert_path.empty() ? "" : " with TLS (check tls_cert / tls_key)"));
    }
    lws_vhost* vh = lws_get_vhost_by_name(context_, "default");
    port_ = vh ? lws_get_vhost_listen_port(vh) : options_.port;
    if (port_ <= 0) port_ = options_.port;
    thread_ = std::thread([this] { ServiceLoop(); });
    // The watchdog wakes the loop so stall timeouts fire even when no producer is sending.
    watchdog_ = std::thread([this] {
      while (!stopping_.load()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        std::lock_guard lock(mutex_);
        if (context_) lws_cancel_service(context_);
      }
    });
    SPLATCAST_LOG_INFO("transport", "listening on {}://{}:{}{}", tls() ? "https" : "http",
                       options_.bind_address, port_,
                       static_root_ ? " (static: " + static_root_->path().string() + ")" : "");
    return Ok();
  }

  int port() const override { return port_; }
  bool tls() const override { return !options_.tls_cert_path.empty(); }

  void Send(SessionId id, OutMessagePtr message) override { SendToMany(std::span<const SessionId>(&id, 1), std::move(message)); }

  void SendToMany(std::span<const SessionId> ids, OutMessagePtr message) override {
    if (!message) return;
    std::vector<uint32_t> need_keyframe;
    {
      std::lock_guard lock(mutex_);
      if (!context_) return;
      int64_t now = NowUs();
      for (SessionId id : ids) {
        auto it = sessions_.find(id);
        if (it == sessions_.end()) continue;
        Enqueue(*it->second, message, now, &need_keyframe);
      }
      lws_cancel_service(context_);
    }
    std::sort(need_keyframe.begin(), need_keyframe.end());
    need_keyframe.erase(std::unique(need_keyframe.begin(), need_keyframe.end()), need_keyframe.end());
    for (uint32_t stream : need_keyframe) handler_->OnKeyframeNeeded(stream);
  }

  void ResetStream(SessionId id, uint32_t stream_id) override {
    std::lock_guard lock(mutex_);
    auto it = sessions_.find(id);
    if (it == sessions_.end()) return;
    DropQueuedFrames(*it->second, stream_id);
    it->second->streams[stream_id].gated = true;
  }

  void Close(SessionId id, uint16_t code, const std::string& reason) override {
    std::lock_guard lock(mutex_);
    auto it = sessions_.find(id);
    if (it == sessions_.end() || !context_) return;
    Session& s = *it->second;
    s.close_pending = true;
    s.close_code = code;
    s.close_reason = reason.substr(0, 120);
    lws_cancel_service(context_);
  }

  void StopAccepting() override { accepting_.store(false); }

  ServerCounters Counters() const override {
    std::lock_guard lock(mutex_);
    ServerCounters c = counters_;
    c.sessions_open = sessions_.size();
    c.queued_bytes = 0;
    c.max_session_queue_bytes = 0;
    for (const auto& [id, s] : sessions_) {
      c.queued_bytes += s->queued_bytes;
      c.max_session_queue_bytes = std::max<uint64_t>(c.max_session_queue_bytes, s->queued_bytes);
    }
    return c;
  }

  std::optional<SessionStats> Stats(SessionId id) const override {
    std::lock_guard lock(mutex_);
    auto it = sessions_.find(id);
    if (it == sessions_.end()) return std::nullopt;
    SessionStats st = it->second->stats;
    st.queue_bytes = it->second->queued_bytes;
    return st;
  }

 private:
  // --- producer side (mutex_ held) ---
  void Enqueue(Session& s, const OutMessagePtr& m, int64_t now, std::vector<uint32_t>* need_keyframe) {
    if (s.close_pending || s.killed) return;
    if (s.queue.empty() && s.audio.empty() && !s.current) s.waiting_since_us = now;
    if (m->audio) {  // late voice is useless: drop the oldest rather than wait or grow
      if (int(s.audio.size()) >= options_.max_queued_audio) {
        s.queued_bytes -= s.audio.front()->bytes.size();
        s.audio.pop_front();
        ++counters_.audio_packets_dropped;
      }
      s.queued_bytes += m->bytes.size();
      s.audio.push_back(m);
      return;
    }
    if (m->stream_id == 0) {
      if (s.queued_control >= options_.max_queued_control) {
        // A client that reads nothing at all: give up on it rather than buffer forever.
        s.close_pending = true;
        s.close_code = 1008;
        s.close_reason = "not reading";
        ++counters_.sessions_dropped_control_overflow;
        return;
      }
      ++s.queued_control;
      s.queued_bytes += m->bytes.size();
      s.queue.push_back(m);
      return;
    }
    StreamQueueState& st = s.streams[m->stream_id];
    if (st.gated && !m->keyframe) {
      ++s.stats.video_frames_dropped;
      ++counters_.video_frames_dropped;
      return;
    }
    bool over = s.queued_video_bytes + m->bytes.size() > options_.max_queue_bytes ||
                st.queued >= options_.max_queued_frames;
    if (over) {
      DropQueuedFrames(s, m->stream_id);
      if (!m->keyframe) {
        st.gated = true;
        ++s.stats.video_frames_dropped;
        ++counters_.video_frames_dropped;
        need_keyframe->push_back(m->stream_id);
        return;
      }
    }
    st.gated = false;
    ++st.queued;
    s.queued_video_bytes += m->bytes.size();
    s.queued_bytes += m->bytes.size();
    s.queue.push_back(m);
  }

  void DropQueuedFrames(Session& s, uint32_t stream_id) {
    for (auto it = s.queue.begin(); it != s.queue.end();) {
      if ((*it)->stream_id == stream_id) {
        s.queued_video_bytes -= (*it)->bytes.size();
        s.queued_bytes -= (*it)->bytes.size();
        ++s.stats.video_frames_dropped;
        ++counters_.video_frames_dropped;
        it = s.queue.erase(it);
      } else {
        ++it;
      }
    }
    s.streams[stream_id].queued = 0;
  }

  // --- service thread ---
  void ServiceLoop() {
    while (!stopping_.load()) {
      if (lws_service(context_, 0) < 0) break;
    }
  }

  static LwsServer* Self(lws* wsi) {
    return static_cast<LwsServer*>(lws_context_user(lws_get_context(wsi)));
  }

  static int WsCallback(lws* wsi, enum lws_callback_reasons reason, void* user, void* in, size_t len) {
    LwsServer* self = Self(wsi);
    auto* pss = static_cast<PerSessionData*>(user);
    switch (reason) {
      case LWS_CALLBACK_ESTABLISHED: return self->OnEstablished(wsi, pss);
      case LWS_CALLBACK_RECEIVE: return self->OnReceive(wsi, pss, static_cast<const uint8_t*>(in), len);
      case LWS_CALLBACK_SERVER_WRITEABLE: return self->OnWritable(wsi, pss);
      case LWS_CALLBACK_CLOSED: self->OnClosed(pss); return 0;
      case LWS_CALLBACK_EVENT_WAIT_CANCELLED: self->OnWake(); return 0;
      // lws 4.1 asks the protocol the connection is bound to, and the vhost's default protocol
      // (this one) is bound until a mount rebinds it.
      case LWS_CALLBACK_HTTP_CONFIRM_UPGRADE: return self->OnConfirmUpgrade(wsi, static_cast<const char*>(in));
      case LWS_CALLBACK_FILTER_PROTOCOL_CONNECTION: return self->OnFilterProtocolConnection(wsi);
      // A connection starts and ends with no HTTP state, whichever protocol it is bound to then.
      case LWS_CALLBACK_SERVER_NEW_CLIENT_INSTANTIATED:
      case LWS_CALLBACK_WSI_DESTROY:
        self->http_.erase(wsi);
        return 0;
      default: return 0;
    }
  }

  int OnEstablished(lws* wsi, PerSessionData* pss) {
    http_.erase(wsi);  // this connection served HTTP before its upgrade
    char peer[128] = {};
    lws_get_peer_simple(wsi, peer, sizeof(peer) - 1);
    std::string ip = peer;
    // OnConfirmUpgrade checked the cap already; this catches an upgrade lws took another way.
    if (OverPerIpCap(ip)) {
      {
        std::lock_guard lock(mutex_);
        ++counters_.sessions_rejected_per_ip;
      }
      pss->id = 0;
      refusals_.Note(RefusalLog::kPerIp, ip, "", NowUs());
      static const char kReason[] = "too many connections from this address";
      lws_close_reason(wsi, LWS_CLOSE_STATUS_POLICY_VIOLATION, (unsigned char*)kReason, sizeof(kReason) - 1);
      return -1;
    }
    SessionId id;
    {
      std::lock_guard lock(mutex_);
      if (!accepting_.load()) {
        ++counters_.sessions_rejected;
        pss->id = 0;
        static const char kReason[] = "server shutting down";
        lws_close_reason(wsi, LWS_CLOSE_STATUS_GOINGAWAY, (unsigned char*)kReason, sizeof(kReason) - 1);
        return -1;
      }
      if (int(sessions_.size()) >= options_.max_sessions) {
        ++counters_.sessions_rejected;
        pss->id = 0;
        lws_close_reason(wsi, LWS_CLOSE_STATUS_POLICY_VIOLATION, (unsigned char*)"server full", 11);
        return -1;
      }
      id = ++next_id_;
      auto s = std::make_unique<Session>();
      s->id = id;
      s->wsi = wsi;
      s->peer_ip = ip;
      sessions_[id] = std::move(s);
      ++counters_.sessions_total;
    }
    pss->id = id;
    ++sessions_per_ip_[ip];
    if (options_.socket_send_buffer_bytes > 0) {
      int bytes = options_.socket_send_buffer_bytes;
      setsockopt(lws_get_socket_fd(wsi), SOL_SOCKET, SO_SNDBUF, &bytes, sizeof(bytes));
    }
    handler_->OnOpen(id, peer);
    return 0;
  }

  int OnReceive(lws* wsi, PerSessionData* pss, const uint8_t* data, size_t len) {
    Session* s = FindSession(pss->id);
    if (!s) return -1;
    if (lws_is_first_fragment(wsi)) {
      s->rx.clear();
      s->rx_binary = lws_frame_is_binary(wsi) != 0;
    }
    if (s->rx.size() + len > options_.max_message_bytes) {
      {
        std::lock_guard lock(mutex_);
        ++counters_.oversized_messages;
      }
      static const char kReason[] = "message too large";
      lws_close_reason(wsi, LWS_CLOSE_STATUS_MESSAGE_TOO_LARGE, (unsigned char*)kReason, sizeof(kReason) - 1);
      return -1;
    }
    s->rx.insert(s->rx.end(), data, data + len);
    if (!lws_is_final_fragment(wsi) || lws_remaining_packet_payload(wsi) != 0) return 0;
    {
      std::lock_guard lock(mutex_);
      ++counters_.messages_in;
      counters_.bytes_in += s->rx.size();
    }
    std::vector<uint8_t> message;
    message.swap(s->rx);
    handler_->OnMessage(pss->id, message, s->rx_binary);
    return 0;
  }

  int OnWritable(lws* wsi, PerSessionData* pss) {
    OutMessagePtr msg;
    size_t offset;
    {
      std::lock_guard lock(mutex_);
      auto it = sessions_.find(pss->id);
      if (it == sessions_.end()) return -1;
      Session& s = *it->second;
      if (s.killed) return -1;
      if (!s.current && !s.audio.empty()) {  // between messages, voice goes first
        s.current = s.audio.front();
        s.audio.pop_front();
        s.offset = 0;
        s.queued_bytes -= s.current->bytes.size();
      }
      if (!s.current) {
        if (s.queue.empty()) {
          if (s.close_pending) {
            lws_close_reason(wsi, lws_close_status(s.close_code), (unsigned char*)s.close_reason.data(),
                             s.close_reason.size());
            return -1;
          }
          return 0;
        }
        s.current = s.queue.front();
        s.queue.pop_front();
        s.offset = 0;
        s.queued_bytes -= s.current->bytes.size();
        if (s.current->stream_id == 0) {
          --s.queued_control;
        } else {
          s.queued_video_bytes -= s.current->bytes.size();
          --s.streams[s.current->stream_id].queued;
        }
      }
      msg = s.current;
      offset = s.offset;
    }
    // One fragment per WRITEABLE. The payload is copied into scratch with LWS_PRE headroom:
    // lws writes the frame header in front of the buffer, and the shared message must stay intact.
    size_t total = msg->bytes.size();
    size_t n = std::min(options_.fragment_bytes, total - offset);
    scratch_.resize(LWS_PRE + n);
    if (n) std::memcpy(scratch_.data() + LWS_PRE, msg->bytes.data() + offset, n);
    int flags = lws_write_ws_flags(LWS_WRITE_BINARY, offset == 0, offset + n == total);
    int written = lws_write(wsi, scratch_.data() + LWS_PRE, n, lws_write_protocol(flags));
    if (written < int(n)) return -1;
    bool more;
    {
      std::lock_guard lock(mutex_);
      auto it = sessions_.find(pss->id);
      if (it == sessions_.end()) return -1;
      Session& s = *it->second;
      s.offset = offset + n;
      s.waiting_since_us = NowUs();
      counters_.bytes_out += n;
      s.stats.bytes_sent += n;
      if (s.offset >= total) {
        ++counters_.messages_out;
        ++s.stats.messages_sent;
        if (msg->audio) {
          ++counters_.audio_packets_out;
        } else if (msg->stream_id != 0) {
          ++counters_.video_frames_out;
          ++s.stats.video_frames_sent;
        }
        s.current.reset();
        s.offset = 0;
      }
      more = s.current || !s.queue.empty() || !s.audio.empty() || s.close_pending;
    }
    if (more) lws_callback_on_writable(wsi);
    return 0;
  }

  void OnClosed(PerSessionData* pss) {
    if (pss->id == 0) return;
    std::string ip;
    {
      std::lock_guard lock(mutex_);
      auto it = sessions_.find(pss->id);
      if (it != sessions_.end()) {
        ip = std::move(it->second->peer_ip);
        sessions_.erase(it);
      }
    }
    if (auto it = sessions_per_ip_.find(ip); it != sessions_per_ip_.end() && --it->second <= 0) {
      sessions_per_ip_.erase(it);
    }
    handler_->OnClose(pss->id);
    pss->id = 0;
  }

  // The loop was woken by lws_cancel_service: ask for WRITEABLE where data waits, drop stalls.
  void OnWake() {
    int64_t now = NowUs();
    refusals_.Flush(now);
    std::lock_guard lock(mutex_);
    for (auto& [id, s] : sessions_) {
      if (s->killed) continue;
      bool pending = s->current || !s->queue.empty() || !s->audio.empty();
      if (pending && now - s->waiting_since_us > int64_t(options_.stall_timeout_ms) * 1000) {
        SPLATCAST_LOG_WARN("transport", "session {}: no progress for {} ms with {} bytes queued: dropping it",
                           id, (now - s->waiting_since_us) / 1000, s->queued_bytes);
        s->killed = true;
        ++counters_.sessions_dropped_stalled;
        lws_set_timeout(s->wsi, PENDING_TIMEOUT_USER_OK, LWS_TO_KILL_ASYNC);
        continue;
      }
      if (pending || s->close_pending) lws_callback_on_writable(s->wsi);
    }
  }

  Session* FindSession(SessionId id) {
    std::lock_guard lock(mutex_);
    auto it = sessions_.find(id);
    return it == sessions_.end() ? nullptr : it->second.get();
  }

  // --- HTTP (service thread) ---

  static int HttpCallback(lws* wsi, enum lws_callback_reasons reason, void* user, void* in, size_t len) {
    LwsServer* self = Self(wsi);
    switch (reason) {
      case LWS_CALLBACK_HTTP: return self->OnHttp(wsi);
      case LWS_CALLBACK_HTTP_WRITEABLE: return self->OnHttpWritable(wsi);
      case LWS_CALLBACK_HTTP_CONFIRM_UPGRADE: return self->OnConfirmUpgrade(wsi, static_cast<const char*>(in));
      // A request body (only a refused method has one) is dropped. The dummy handler would
      // complete the transaction on BODY_COMPLETION, under the answer we are still sending.
      case LWS_CALLBACK_HTTP_BODY:
      case LWS_CALLBACK_HTTP_BODY_COMPLETION:
        return 0;
      // lws rebinds the protocol (HTTP_DROP_PROTOCOL) for every request, pipelined ones
      // included, so only the end of the connection ends its state.
      case LWS_CALLBACK_SERVER_NEW_CLIENT_INSTANTIATED:
      case LWS_CALLBACK_CLOSED_HTTP:
      case LWS_CALLBACK_WSI_DESTROY:
        self->http_.erase(wsi);
        break;
      default:
        break;
    }
    return lws_callback_http_dummy(wsi, reason, user, in, len);
  }

  static std::optional<std::string> CopyHeader(lws* wsi, lws_token_indexes token) {
    int n = lws_hdr_total_length(wsi, token);
    if (n <= 0) return std::nullopt;
    std::vector<char> buf(size_t(n) + 1);
    int got = lws_hdr_copy(wsi, buf.data(), n + 1, token);
    if (got < 0) return std::nullopt;
    return std::string(buf.data(), size_t(got));
  }

  static bool IsH2Stream(lws* wsi) { return lws_get_network_wsi(wsi) != wsi; }

  // A request is parsed: note it, let go of the header table, answer from WRITEABLE.
  int OnHttp(lws* wsi) {
    {
      std::lock_guard lock(mutex_);
      ++counters_.http_requests;
    }
    HttpRequest request;
    if (lws_hdr_total_length(wsi, WSI_TOKEN_GET_URI) > 0) {
      request.path = CopyHeader(wsi, WSI_TOKEN_GET_URI).value_or("");
    } else if (lws_hdr_total_length(wsi, WSI_TOKEN_HEAD_URI) > 0) {
      request.method = HttpRequest::kHead;
      request.path = CopyHeader(wsi, WSI_TOKEN_HEAD_URI).value_or("");
    } else {
      request.method = HttpRequest::kOther;  // POST, PUT, ...: 405, then close
    }
    // A refused method may have a body that lws goes on reading: it keeps its table.
    bool detach = request.method != HttpRequest::kOther && !IsH2Stream(wsi);
    HttpConnection& c = http_[wsi];
    if (c.queued.size() >= kMaxQueuedHttpRequests) {
      c.close_when_done = true;
    } else if (!c.close_when_done) {
      c.queued.push_back(std::move(request));
    }
    if (detach) lws_http_headers_detach(wsi);
    lws_set_timeout(wsi, PENDING_TIMEOUT_HTTP_CONTENT, kHttpStallTimeoutS);
    lws_callback_on_writable(wsi);
    return 0;
  }

  // Builds the answer to one request (headers formatted, body or file ready).
  HttpTransfer Answer(lws* wsi, const HttpRequest& request) {
    bool head = request.method == HttpRequest::kHead;
    if (request.method == HttpRequest::kOther) {
      HttpTransfer t = Text(wsi, HTTP_STATUS_METHOD_NOT_ALLOWED, "method not allowed\n", false);
      t.close_after = true;
      return t;
    }
    std::optional<std::string> relative = SanitizeRequestPath(request.path);
    if (!relative) return Text(wsi, HTTP_STATUS_BAD_REQUEST, "bad request path\n", head);
    const std::string& path = request.path;
    if (std::find(options_.dynamic_paths.begin(), options_.dynamic_paths.end(), path) !=
        options_.dynamic_paths.end()) {
      std::optional<HttpResponse> r = handler_->OnHttpGet(path);
      if (!r) return Text(wsi, HTTP_STATUS_NOT_FOUND, "not found\n", head);
      HttpTransfer t;
      t.body = std::move(r->body);
      Prepare(wsi, &t, unsigned(r->status), r->content_type, t.body.size(), "no-store", head);
      return t;
    }
    if (!static_root_) {
      if (relative->empty() || *relative == "index.html") {
        HttpTransfer t;
        t.body = kPlaceholderPage;
        Prepare(wsi, &t, HTTP_STATUS_OK, "text/html; charset=utf-8", t.body.size(), "no-store", head);
        return t;
      }
      return Text(wsi, HTTP_STATUS_NOT_FOUND, "not found\n", head);
    }
    HttpTransfer t;
    switch (static_root_->Lookup(*relative, &t.file)) {
      case StaticLookup::kFound: break;
      case StaticLookup::kNotFound: return Text(wsi, HTTP_STATUS_NOT_FOUND, "not found\n", head);
      case StaticLookup::kForbidden: return Text(wsi, HTTP_STATUS_FORBIDDEN, "forbidden\n", head);
    }
    // No validators (ETag) yet: the browser revalidates every time, which is a full download.
    std::string type = t.file.content_type;
    Prepare(wsi, &t, HTTP_STATUS_OK, type, t.file.size, "no-cache", head);
    return t;
  }

  HttpTransfer Text(lws* wsi, unsigned status, std::string_view text, bool head) {
    HttpTransfer t;
    t.body = std::string(text);
    Prepare(wsi, &t, status, "text/plain; charset=utf-8", t.body.size(), "no-store", head);
    return t;
  }

  // Formats the status line and headers into t->head.
  void Prepare(lws* wsi, HttpTransfer* t, unsigned status, const std::string& content_type, uint64_t length,
               std::string_view cache_control, bool head) {
    if (status >= 400) {
      std::lock_guard lock(mutex_);
      ++counters_.http_errors;
    }
    uint8_t buf[LWS_PRE + 1024];
    uint8_t *start = buf + LWS_PRE, *p = start, *end = buf + sizeof(buf) - 1;
    auto add = [&](const char* name, std::string_view value) {
      return lws_add_http_header_by_name(wsi, reinterpret_cast<const unsigned char*>(name),
                                         reinterpret_cast<const unsigned char*>(value.data()),
                                         int(value.size()), &p, end) == 0;
    };
    bool ok = lws_add_http_common_headers(wsi, status, content_type.c_str(), lws_filepos_t(length), &p, end) == 0 &&
              add("cache-control:", cache_control) && add("x-content-type-options:", "nosniff") &&
              (status != HTTP_STATUS_METHOD_NOT_ALLOWED || add("allow:", "GET, HEAD")) &&
              (status != HTTP_STATUS_METHOD_NOT_ALLOWED || add("connection:", "close")) &&
              lws_finalize_http_header(wsi, &p, end) == 0;
    t->head = ok ? std::string(reinterpret_cast<char*>(start), size_t(p - start)) : std::string();
    t->offset = 0;
    t->remaining = head ? 0 : length;
  }

  // One write per WRITEABLE: the head, then the body in pieces; then the next queued answer, or
  // the end of the lws transaction.
  int OnHttpWritable(lws* wsi) {
    auto it = http_.find(wsi);
    if (it == http_.end()) return 0;
    HttpConnection& c = it->second;
    bool h2 = IsH2Stream(wsi);
    if (!c.current) {
      if (c.queued.empty()) {
        if (lws_send_pipe_choked(wsi)) {  // never complete while lws still buffers our bytes
          lws_callback_on_writable(wsi);
          return 0;
        }
        bool close = c.close_when_done;
        http_.erase(it);
        if (close) return -1;
        return lws_http_transaction_completed(wsi) ? -1 : 0;
      }
      c.current = Answer(wsi, c.queued.front());
      c.queued.pop_front();
      if (c.current->head.empty()) return -1;  // the headers did not fit: give up on it
    }
    HttpTransfer& t = *c.current;
    if (!t.head.empty()) {
      // h2 ends a stream with no body on its HEADERS frame.
      int flags = LWS_WRITE_HTTP_HEADERS | (h2 && t.remaining == 0 ? LWS_WRITE_H2_STREAM_END : 0);
      std::vector<uint8_t> buf(LWS_PRE + t.head.size());
      std::memcpy(buf.data() + LWS_PRE, t.head.data(), t.head.size());
      if (lws_write(wsi, buf.data() + LWS_PRE, t.head.size(), lws_write_protocol(flags)) < int(t.head.size())) {
        return -1;
      }
      t.head.clear();
    } else if (t.remaining > 0) {
      uint64_t limit = kHttpChunkBytes;
      if (h2) {
        // One DATA frame per write: at most the default SETTINGS_MAX_FRAME_SIZE, and within the
        // peer's flow-control window (lws asks again once the window opens).
        limit = kH2FrameBytes;
        lws_fileofs_t allowance = lws_get_peer_write_allowance(wsi);
        if (allowance == 0) {
          lws_callback_on_writable(wsi);
          return 0;
        }
        if (allowance > 0) limit = std::min<uint64_t>(limit, uint64_t(allowance));
      }
      size_t n = size_t(std::min<uint64_t>(t.remaining, limit));
      http_scratch_.resize(LWS_PRE + n);
      uint8_t* data = http_scratch_.data() + LWS_PRE;
      if (t.file.fd.valid()) {
        if (!ReadFully(t.file.fd.get(), data, n, t.offset)) {
          SPLATCAST_LOG_WARN("transport", "{}: read failed at byte {} ({}): closing the connection",
                             t.file.path.string(), t.offset, std::strerror(errno));
          return -1;
        }
      } else {
        std::memcpy(data, t.body.data() + t.offset, n);
      }
      bool last = n == t.remaining;
      if (lws_write(wsi, data, n, last ? LWS_WRITE_HTTP_FINAL : LWS_WRITE_HTTP) < int(n)) return -1;
      t.offset += n;
      t.remaining -= n;
    }
    lws_set_timeout(wsi, PENDING_TIMEOUT_HTTP_CONTENT, kHttpStallTimeoutS);  // progress
    if (t.head.empty() && t.remaining == 0) {
      bool close = t.close_after;
      c.current.reset();
      if (close) return -1;
      // An h2 stream carries one request, and lws wants it completed with its last write.
      if (h2) {
        http_.erase(it);
        return lws_http_transaction_completed(wsi) ? -1 : 0;
      }
    }
    lws_callback_on_writable(wsi);
    return 0;
  }

  // The WebSocket upgrade, before lws accepts it: Origin and per-IP checks. A refusal is a
  // complete HTTP answer (403 / 429), after which lws closes the connection.
  int OnConfirmUpgrade(lws* wsi, const char* upgrade) {
    if (!upgrade || strcasecmp(upgrade, "websocket") != 0) return 0;
    if (http_.count(wsi)) return -1;  // an upgrade pipelined behind HTTP answers: hang up
    switch (CheckUpgrade(wsi)) {
      case UpgradeCheck::kOk: return 0;
      case UpgradeCheck::kOrigin: return RefuseUpgrade(wsi, HTTP_STATUS_FORBIDDEN, "origin not allowed\n");
      case UpgradeCheck::kPerIp: return RefuseUpgrade(wsi, 429, "too many connections from this address\n");
    }
    return -1;
  }

  // WebSocket over HTTP/2 (RFC 8441) does not pass through CONFIRM_UPGRADE in lws 4.1: check
  // it here, where refusing just ends the stream.
  int OnFilterProtocolConnection(lws* wsi) {
    if (!IsH2Stream(wsi)) return 0;  // HTTP/1.1: OnConfirmUpgrade decided already
    return CheckUpgrade(wsi) == UpgradeCheck::kOk ? 0 : 1;
  }

  enum class UpgradeCheck { kOk, kOrigin, kPerIp };

  // Counts and logs (aggregated) a refusal.
  UpgradeCheck CheckUpgrade(lws* wsi) {
    if (!options_.allowed_origins.empty()) {
      std::optional<std::string> origin = CopyHeader(wsi, WSI_TOKEN_ORIGIN);
      if (origin && std::find(options_.allowed_origins.begin(), options_.allowed_origins.end(), *origin) ==
                        options_.allowed_origins.end()) {
        {
          std::lock_guard lock(mutex_);
          ++counters_.sessions_rejected_origin;
        }
        refusals_.Note(RefusalLog::kOrigin, PeerIp(wsi), *origin, NowUs());
        return UpgradeCheck::kOrigin;
      }
    }
    std::string ip = PeerIp(wsi);
    if (OverPerIpCap(ip)) {
      {
        std::lock_guard lock(mutex_);
        ++counters_.sessions_rejected_per_ip;
      }
      refusals_.Note(RefusalLog::kPerIp, ip, "", NowUs());
      return UpgradeCheck::kPerIp;
    }
    return UpgradeCheck::kOk;
  }

  bool OverPerIpCap(const std::string& ip) const {
    if (options_.max_sessions_per_ip <= 0) return false;
    auto it = sessions_per_ip_.find(ip);
    return it != sessions_per_ip_.end() && it->second >= options_.max_sessions_per_ip;
  }

  // Headers and body in one write; returning 1 tells lws the answer is done (it then completes
  // the transaction itself).
  int RefuseUpgrade(lws* wsi, unsigned status, std::string_view body) {
    {
      std::lock_guard lock(mutex_);
      ++counters_.http_errors;
    }
    uint8_t buf[LWS_PRE + 1024];
    uint8_t *start = buf + LWS_PRE, *p = start, *end = buf + sizeof(buf) - 1;
    static const char kType[] = "text/plain; charset=utf-8";
    static const char kClose[] = "close";  // lws 4.1 does not reuse a connection after this
    if (lws_add_http_common_headers(wsi, status, kType, lws_filepos_t(body.size()), &p, end) ||
        lws_add_http_header_by_token(wsi, WSI_TOKEN_CONNECTION, reinterpret_cast<const unsigned char*>(kClose),
                                     int(sizeof(kClose) - 1), &p, end) ||
        lws_finalize_http_header(wsi, &p, end) || size_t(end - p) < body.size()) {
      return -1;
    }
    std::memcpy(p, body.data(), body.size());
    p += body.size();
    if (lws_write(wsi, start, size_t(p - start), LWS_WRITE_HTTP_HEADERS) != int(p - start)) return -1;
    return 1;
  }

  ServerOptions options_;
  Handler* handler_;
  lws_protocols protocols_[3];
  lws_http_mount root_mount_;
  lws_retry_bo_t retry_;
  lws_protocol_vhost_options pvo_default_;
  lws_protocol_vhost_options pvo_;
  std::optional<StaticRoot> static_root_;  // nullopt: the placeholder page
  int port_ = 0;

  mutable std::mutex mutex_;  // guards sessions_, counters_, context_ (for cancel vs destroy)
  lws_context* context_ = nullptr;
  std::unordered_map<SessionId, std::unique_ptr<Session>> sessions_;
  ServerCounters counters_;
  SessionId next_id_ = 0;
  std::vector<uint8_t> scratch_;  // service thread only
  // Service thread only: HTTP responses in flight, WebSocket sessions per peer IP, refusals.
  std::unordered_map<lws*, HttpConnection> http_;
  std::vector<uint8_t> http_scratch_;
  std::unordered_map<std::string, int> sessions_per_ip_;
  RefusalLog refusals_;
  std::atomic<bool> stopping_{false};
  std::atomic<bool> accepting_{true};
  std::thread thread_;
  std::thread watchdog_;
};

}  // namespace

Result<std::unique_ptr<WebSocketServer>> WebSocketServer::Start(const ServerOptions& options, Handler* handler) {
  SPLATCAST_RETURN_IF_ERROR(options.Validate());
  auto server = std::make_unique<LwsServer>(options, handler);
  SPLATCAST_RETURN_IF_ERROR(server->Init());
  return std::unique_ptr<WebSocketServer>(std::move(server));
}

void RouteLwsLogs() {
  static std::once_flag once;
  std::call_once(once, [] {
    int level = LLL_ERR | LLL_WARN;
    if (spdlog::should_log(spdlog::level::debug)) level |= LLL_NOTICE;
    lws_set_log_level(level, &LwsEmit);
  });
}

}  // namespace splatcast::transport
