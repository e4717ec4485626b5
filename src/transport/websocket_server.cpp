#include <splatcast/transport/websocket_server.h>

#include <libwebsockets.h>
#include <sys/socket.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstring>
#include <deque>
#include <filesystem>
#include <mutex>
#include <thread>
#include <unordered_map>

#include <splatcast/core/log.h>

namespace splatcast::transport {

Status ServerOptions::Validate() const {
  auto bad = [](const std::string& m) { return Unexpected(ErrorCode::kInvalidArgument, "server: " + m); };
  if (port < 0 || port > 65535) return bad("port " + std::to_string(port) + " outside 0..65535");
  if (tls_cert_path.empty() != tls_key_path.empty()) return bad("tls needs both cert and key");
  if (max_message_bytes < 64 || max_message_bytes > (64u << 20)) return bad("max_message_bytes outside 64..64 MiB");
  if (fragment_bytes < 1024 || fragment_bytes > (1u << 20)) return bad("fragment_bytes outside 1 KiB..1 MiB");
  if (max_queue_bytes < 64 * 1024) return bad("max_queue_bytes below 64 KiB");
  if (max_queued_frames < 1) return bad("max_queued_frames below 1");
  if (max_queued_control < 8) return bad("max_queued_control below 8");
  if (stall_timeout_ms < 100) return bad("stall_timeout_ms below 100");
  if (socket_send_buffer_bytes != 0 && (socket_send_buffer_bytes < 4096 || socket_send_buffer_bytes > (64 << 20))) {
    return bad("socket_send_buffer_bytes outside 4 KiB..64 MiB (or 0)");
  }
  if (max_sessions < 1) return bad("max_sessions below 1");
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
  // Service thread only.
  OutMessagePtr current;
  size_t offset = 0;
  std::vector<uint8_t> rx;
  bool rx_binary = true;
};

struct PerSessionData {
  SessionId id;
};

struct HttpPerSession {
  std::string* body;  // owned; freed on close
  bool sent;
};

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
    protocols_[0] = {"http", &LwsServer::HttpCallback, sizeof(HttpPerSession), 0, 0, nullptr, 0};
    protocols_[1] = {"splatcast.v1", &LwsServer::WsCallback, sizeof(PerSessionData),
                     options_.fragment_bytes, 0, nullptr, options_.fragment_bytes};
    protocols_[2] = {nullptr, nullptr, 0, 0, 0, nullptr, 0};

    // Dynamic endpoints first; the static (or placeholder) mount at "/" last.
    dynamic_mounts_.resize(options_.dynamic_paths.size());
    for (size_t i = 0; i < options_.dynamic_paths.size(); ++i) {
      lws_http_mount& m = dynamic_mounts_[i];
      std::memset(&m, 0, sizeof(m));
      m.mountpoint = options_.dynamic_paths[i].c_str();
      m.mountpoint_len = uint8_t(options_.dynamic_paths[i].size());
      m.origin = "http";
      m.origin_protocol = LWSMPRO_CALLBACK;
    }
    std::memset(&root_mount_, 0, sizeof(root_mount_));
    root_mount_.mountpoint = "/";
    root_mount_.mountpoint_len = 1;
    std::error_code ec;
    serve_files_ = !options_.static_dir.empty() &&
                   std::filesystem::is_regular_file(std::filesystem::path(options_.static_dir) / "index.html", ec);
    if (serve_files_) {
      static_dir_ = std::filesystem::absolute(options_.static_dir, ec).string();
      root_mount_.origin = static_dir_.c_str();
      root_mount_.def = "index.html";
      root_mount_.origin_protocol = LWSMPRO_FILE;
    } else {
      if (!options_.static_dir.empty()) {
        SPLATCAST_LOG_WARN("transport", "static_dir '{}' has no index.html: serving a placeholder page",
                           options_.static_dir);
      }
      root_mount_.origin = "http";
      root_mount_.origin_protocol = LWSMPRO_CALLBACK;
    }
    for (size_t i = 0; i < dynamic_mounts_.size(); ++i) {
      dynamic_mounts_[i].mount_next = (i + 1 < dynamic_mounts_.size()) ? &dynamic_mounts_[i + 1] : &root_mount_;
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
    info.mounts = dynamic_mounts_.empty() ? &root_mount_ : dynamic_mounts_.data();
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
                       options_.bind_address, port_, serve_files_ ? " (static: " + static_dir_ + ")" : "");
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
    if (s.queue.empty() && !s.current) s.waiting_since_us = now;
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
      default: return 0;
    }
  }

  int OnEstablished(lws* wsi, PerSessionData* pss) {
    char peer[128] = {};
    lws_get_peer_simple(wsi, peer, sizeof(peer));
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
      sessions_[id] = std::move(s);
      ++counters_.sessions_total;
    }
    pss->id = id;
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
        if (msg->stream_id != 0) {
          ++counters_.video_frames_out;
          ++s.stats.video_frames_sent;
        }
        s.current.reset();
        s.offset = 0;
      }
      more = s.current || !s.queue.empty() || s.close_pending;
    }
    if (more) lws_callback_on_writable(wsi);
    return 0;
  }

  void OnClosed(PerSessionData* pss) {
    if (pss->id == 0) return;
    {
      std::lock_guard lock(mutex_);
      sessions_.erase(pss->id);
    }
    handler_->OnClose(pss->id);
    pss->id = 0;
  }

  // The loop was woken by lws_cancel_service: ask for WRITEABLE where data waits, drop stalls.
  void OnWake() {
    std::lock_guard lock(mutex_);
    int64_t now = NowUs();
    for (auto& [id, s] : sessions_) {
      if (s->killed) continue;
      bool pending = s->current || !s->queue.empty();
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

  static int HttpCallback(lws* wsi, enum lws_callback_reasons reason, void* user, void* in, size_t len) {
    LwsServer* self = Self(wsi);
    auto* hps = static_cast<HttpPerSession*>(user);
    switch (reason) {
      case LWS_CALLBACK_HTTP: return self->OnHttp(wsi, hps);
      case LWS_CALLBACK_HTTP_WRITEABLE: {
        if (!hps || !hps->body || hps->sent) break;
        std::vector<uint8_t> buf(LWS_PRE + hps->body->size());
        std::memcpy(buf.data() + LWS_PRE, hps->body->data(), hps->body->size());
        hps->sent = true;
        if (lws_write(wsi, buf.data() + LWS_PRE, hps->body->size(), LWS_WRITE_HTTP_FINAL) <
            int(hps->body->size())) {
          return 1;
        }
        if (lws_http_transaction_completed(wsi)) return -1;
        return 0;
      }
      case LWS_CALLBACK_CLOSED_HTTP:
      case LWS_CALLBACK_HTTP_DROP_PROTOCOL:
        if (hps && hps->body) {
          delete hps->body;
          hps->body = nullptr;
        }
        break;
      default:
        break;
    }
    return lws_callback_http_dummy(wsi, reason, user, in, len);
  }

  int OnHttp(lws* wsi, HttpPerSession* hps) {
    if (!hps) return -1;
    char uri[256] = {};
    if (lws_hdr_copy(wsi, uri, sizeof(uri), WSI_TOKEN_GET_URI) <= 0) {
      return lws_return_http_status(wsi, HTTP_STATUS_METHOD_NOT_ALLOWED, nullptr) ? -1 : 0;
    }
    {
      std::lock_guard lock(mutex_);
      ++counters_.http_requests;
    }
    std::string path(uri);
    if (auto q = path.find('?'); q != std::string::npos) path.resize(q);
    HttpResponse response;
    bool dynamic = std::find(options_.dynamic_paths.begin(), options_.dynamic_paths.end(), path) !=
                   options_.dynamic_paths.end();
    if (dynamic) {
      auto r = handler_->OnHttpGet(path);
      if (!r) return lws_return_http_status(wsi, HTTP_STATUS_NOT_FOUND, nullptr) ? -1 : 0;
      response = std::move(*r);
    } else if (path == "/" || path == "/index.html") {
      response.content_type = "text/html; charset=utf-8";
      response.body = kPlaceholderPage;
    } else {
      return lws_return_http_status(wsi, HTTP_STATUS_NOT_FOUND, nullptr) ? -1 : 0;
    }
    hps->body = new std::string(std::move(response.body));
    hps->sent = false;
    uint8_t buf[LWS_PRE + 1024];
    uint8_t *start = buf + LWS_PRE, *p = start, *end = buf + sizeof(buf) - 1;
    if (lws_add_http_common_headers(wsi, unsigned(response.status), response.content_type.c_str(),
                                    hps->body->size(), &p, end)) {
      return 1;
    }
    static const char kNoCache[] = "no-store";
    if (lws_add_http_header_by_token(wsi, WSI_TOKEN_HTTP_CACHE_CONTROL, (const unsigned char*)kNoCache,
                                     sizeof(kNoCache) - 1, &p, end)) {
      return 1;
    }
    if (lws_finalize_write_http_header(wsi, start, &p, end)) return 1;
    lws_callback_on_writable(wsi);
    return 0;
  }

  ServerOptions options_;
  Handler* handler_;
  lws_protocols protocols_[3];
  std::vector<lws_http_mount> dynamic_mounts_;
  lws_http_mount root_mount_;
  lws_retry_bo_t retry_;
  lws_protocol_vhost_options pvo_default_;
  lws_protocol_vhost_options pvo_;
  std::string static_dir_;
  bool serve_files_ = false;
  int port_ = 0;

  mutable std::mutex mutex_;  // guards sessions_, counters_, context_ (for cancel vs destroy)
  lws_context* context_ = nullptr;
  std::unordered_map<SessionId, std::unique_ptr<Session>> sessions_;
  ServerCounters counters_;
  SessionId next_id_ = 0;
  std::vector<uint8_t> scratch_;  // service thread only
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
