#include "daemon.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include <google/protobuf/stubs/logging.h>

#include <splatcast/arkit/blendshapes.h>
#include <splatcast/auth/token.h>
#include <splatcast/core/log.h>
#include <splatcast/dataset/sequence.h>
#include <splatcast/ingest/ingest.h>
#include <splatcast/lifecycle/lifecycle.h>
#include <splatcast/osc/mocap.h>
#include <splatcast/pipeline/avatar_pipeline.h>
#include <splatcast/transport/websocket_server.h>

#include "frame_sources.h"
#include "metrics.h"
#include "replayer.h"
#include "splatcast/v1/client.pb.h"
#include "splatcast/v1/server.pb.h"

namespace splatcast::server {
namespace {

using transport::SessionId;
namespace fs = std::filesystem;

int64_t NowUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// A key or token file named by a config key, or else by an environment variable ("" = none).
std::string KeyPath(const std::string& configured, const char* env) {
  if (!configured.empty()) return configured;
  const char* e = std::getenv(env);
  return e ? e : "";
}

Result<std::vector<uint8_t>> LoadSecret(const std::string& path, const std::string& what) {
  auto key = auth::LoadKeyFile(path);
  if (!key) return Unexpected(key.error().WithContext(what));
  if (key->size() < auth::kMinKeyBytes) {
    return Unexpected(ErrorCode::kInvalidArgument, what + ": " + path + " holds " + std::to_string(key->size()) +
                                                       " bytes, at least " + std::to_string(auth::kMinKeyBytes) + " needed");
  }
  return key;
}

struct AvatarState {
  AvatarConfig config;
  std::string room;
  std::shared_ptr<pipeline::Mailbox> mailbox;
  std::unique_ptr<pipeline::AvatarPipeline> pipeline;
  uint32_t h264_stream = 0;
  uint32_t jpeg_stream = 0;
  v1::OrbitCamera camera;
  std::atomic<int64_t> last_phone_us{0};  // a phone (ingest) frame arrived
  std::mutex rec_mutex;                   // guards recorder, replay, override weights
  std::optional<dataset::RecordingWriter> recorder;
  int64_t last_flush_us = 0;
  std::unique_ptr<Replayer> replay;
  std::unique_ptr<Replayer> idle;
  arkit::BlendshapeFrame override_frame;
  bool live_reported = false;             // last liveness broadcast (housekeeping thread)
  Histogram latency{LatencyBuckets()};    // mocap receive -> handed to transport
  Histogram render_time{LatencyBuckets()};
  Histogram encode_time{LatencyBuckets()};
};

struct StreamState {
  uint32_t id = 0;
  AvatarState* avatar = nullptr;
  v1::Codec codec = v1::CODEC_H264;
  std::vector<SessionId> subscribers;  // under Daemon::mutex_
};

struct RoomState {
  RoomConfig config;                  // token may change on reload (under Daemon::mutex_)
  std::vector<uint8_t> token_key;     // signed join tokens; empty = none (under Daemon::mutex_)
  std::vector<AvatarState*> avatars;
  std::map<SessionId, std::string> viewers;  // id -> name
};

struct SessionState {
  std::string room;  // "" = not in a room
  std::string name;
  std::string peer;
  std::set<uint32_t> subscriptions;
  int protocol_errors = 0;
  int bad_tokens = 0;
  bool admin = false;  // may use control actions (no admin token configured, or it was given)
  int64_t rtt_us = 0;
  uint32_t last_ack = 0;
};

class DaemonImpl final : public Daemon, public transport::Handler, public pipeline::ChunkSink {
 public:
  explicit DaemonImpl(const ServerConfig& config, const DaemonOptions& options) : config_(config), options_(options) {}

  ~DaemonImpl() override {
    stop_.store(true);
    if (housekeeping_.joinable()) housekeeping_.join();
    if (ingest_) ingest_->Stop();
    for (auto& [id, a] : avatars_) {
      std::lock_guard lock(a->rec_mutex);
      a->replay.reset();
      a->idle.reset();
      if (a->recorder) (void)a->recorder->Close();
    }
    for (auto& [id, a] : avatars_) {
      if (a->pipeline) a->pipeline->Stop();  // no more OnChunk
    }
    server_.reset();  // closes sessions and joins the service thread (OnClose reads the pipelines)
    for (auto& [id, a] : avatars_) a->pipeline.reset();
  }

  Status Init() {
    // Avatars, streams, pipelines.
    uint32_t next_stream = 1;
    for (const auto& rc : config_.rooms) {
      auto room = std::make_unique<RoomState>();
      room->config = rc;
      for (const auto& ac : rc.avatars) {
        auto a = std::make_unique<AvatarState>();
        a->config = ac;
        a->room = rc.id;
        a->camera.set_distance(ac.camera_distance);
        a->h264_stream = next_stream++;
        if (config_.jpeg) a->jpeg_stream = next_stream++;
        room->avatars.push_back(a.get());
        streams_[a->h264_stream] = StreamState{a->h264_stream, a.get(), v1::CODEC_H264, {}};
        if (a->jpeg_stream) streams_[a->jpeg_stream] = StreamState{a->jpeg_stream, a.get(), v1::CODEC_JPEG, {}};
        avatars_[ac.id] = std::move(a);
      }
      rooms_[rc.id] = std::move(room);
    }
    SPLATCAST_RETURN_IF_ERROR(StartIngest());
    for (auto& [id, a] : avatars_) {
      if (!a->mailbox) a->mailbox = std::make_shared<pipeline::Mailbox>();
      auto source = MakeFrameSource(a->config, config_);
      if (!source && options_.demo) {
        SPLATCAST_LOG_WARN("server", "{}; using the synthetic test pattern instead", source.error().message);
        AvatarConfig synthetic = a->config;
        synthetic.source = "synthetic";
        source = MakeFrameSource(synthetic, config_);
      }
      if (!source) return Unexpected(source.error());
      pipeline::PipelineOptions po;
      po.avatar_id = id;
      po.fps = config_.fps;
      po.width = config_.width;
      po.height = config_.height;
      po.smoothing = config_.smoothing;
      po.one_euro.min_cutoff_hz = config_.smoothing_min_cutoff;
      po.one_euro.beta = config_.smoothing_beta;
      po.min_idr_interval_ms = config_.min_idr_interval_ms;
      std::vector<pipeline::StreamSpec> specs;
      pipeline::StreamSpec h264;
      h264.stream_id = a->h264_stream;
      h264.encoder.codec = encode::Codec::kH264;
      h264.encoder.bitrate_kbps = config_.bitrate_kbps;
      h264.encoder.vbv_frames = config_.vbv_frames;
      h264.encoder.threads = config_.encode_threads;
      specs.push_back(h264);
      if (a->jpeg_stream) {
        pipeline::StreamSpec jpeg;
        jpeg.stream_id = a->jpeg_stream;
        jpeg.encoder.codec = encode::Codec::kJpeg;
        jpeg.encoder.jpeg_quality = config_.jpeg_quality;
        specs.push_back(jpeg);
      }
      auto p = pipeline::AvatarPipeline::Start(po, std::move(*source), specs, a->mailbox, this);
      if (!p) return Unexpected(p.error());
      a->pipeline = std::move(*p);
      pipeline::ViewParams view;
      view.distance = a->config.camera_distance;
      a->pipeline->SetView(view);
      if (!a->config.idle.empty()) SPLATCAST_RETURN_IF_ERROR(StartIdle(*a));
    }
    auto secrets = LoadSecrets(config_);
    if (!secrets) return Unexpected(secrets.error());
    ApplySecrets(config_, std::move(*secrets));
    applied_ = config_;
    // Transport last: nobody connects before everything it could ask for exists.
    transport::ServerOptions so;
    so.bind_address = config_.bind;
    so.port = config_.port;
    so.static_dir = config_.static_dir;
    so.tls_cert_path = config_.tls_cert;
    so.tls_key_path = config_.tls_key;
    so.max_message_bytes = size_t(config_.max_message_bytes);
    so.max_sessions = config_.max_sessions;
    so.stall_timeout_ms = config_.stall_timeout_ms;
    so.max_queue_bytes = size_t(config_.max_queue_bytes);
    so.max_queued_frames = config_.max_queued_frames;
    so.socket_send_buffer_bytes = config_.send_buffer_bytes;
    auto server = transport::WebSocketServer::Start(so, this);
    if (!server) return Unexpected(server.error());
    server_ = std::move(*server);
    ready_.store(true, std::memory_order_release);
    housekeeping_ = std::thread([this] { Housekeeping(); });
    return Ok();
  }

  // ---------------------------------------------------------------- keys, draining, reload
  // The admin token and every room's signing key, read from files (config or environment).
  struct Secrets {
    std::vector<uint8_t> admin_token;
    std::map<std::string, std::vector<uint8_t>> room_keys;  // room id -> HMAC key
  };

  static Result<Secrets> LoadSecrets(const ServerConfig& c) {
    Secrets out;
    if (std::string path = KeyPath(c.admin_token_file, "SPLATCAST_ADMIN_TOKEN_FILE"); !path.empty()) {
      auto t = LoadSecret(path, "server.admin_token_file");
      if (!t) return Unexpected(t.error());
      out.admin_token = std::move(*t);
    }
    std::vector<uint8_t> shared;
    if (std::string path = KeyPath(c.token_key_file, "SPLATCAST_TOKEN_KEY_FILE"); !path.empty()) {
      auto k = LoadSecret(path, "server.token_key_file");
      if (!k) return Unexpected(k.error());
      shared = std::move(*k);
    }
    for (const auto& r : c.rooms) {
      if (r.token_key_file.empty()) {
        if (!shared.empty()) out.room_keys[r.id] = shared;
        continue;
      }
      auto k = LoadSecret(r.token_key_file, "rooms '" + r.id + "' token_key_file");
      if (!k) return Unexpected(k.error());
      out.room_keys[r.id] = std::move(*k);
    }
    return out;
  }

  void ApplySecrets(const ServerConfig& c, Secrets secrets) {
    std::lock_guard lock(mutex_);
    admin_token_ = std::move(secrets.admin_token);
    if (admin_token_.empty() && c.recording_enabled) {
      SPLATCAST_LOG_WARN("server", "no admin token (server.admin_token_file): every viewer may record, replay and set "
                         "blendshapes; recordings are capped at recording.max_files and recording.max_mb");
    }
    for (const auto& rc : c.rooms) {
      auto it = rooms_.find(rc.id);
      if (it == rooms_.end()) continue;
      it->second->config.token = rc.token;
      it->second->token_key = std::move(secrets.room_keys[rc.id]);
    }
  }

  lifecycle::CapacityLimits Limits() const {
    return {config_.max_sessions, config_.max_active_rooms, double(config_.ready_below)};
  }

  lifecycle::Load CurrentLoad() {
    lifecycle::Load load;
    load.sessions = int(server_->Counters().sessions_open);
    std::lock_guard lock(mutex_);
    for (const auto& [rid, r] : rooms_) load.active_rooms += r->viewers.empty() ? 0 : 1;
    return load;
  }

  bool Drain() override {
    lifecycle::DrainSteps steps;
    steps.stop_accepting = [this] { server_->StopAccepting(); };
    steps.notify_clients = [this] {
      std::vector<SessionId> ids;
      {
        std::lock_guard lock(mutex_);
        for (const auto& [id, s] : sessions_) ids.push_back(id);
      }
      v1::ServerMessage m;
      m.mutable_error()->set_code(v1::Error::CODE_SHUTTING_DOWN);
      m.mutable_error()->set_message("the server is shutting down; reconnect to continue");
      SendToIds(ids, m);
      for (SessionId id : ids) server_->Close(id, 1001, "server shutting down");  // after the error
    };
    steps.finish_recordings = [this] {
      for (auto& [id, a] : avatars_) {
        std::lock_guard lock(a->rec_mutex);
        if (!a->recorder) continue;
        std::string path = a->recorder->path().string();
        int64_t frames = int64_t(a->recorder->frames_written());
        Status st = a->recorder->Close();
        a->recorder.reset();
        if (st) {
          SPLATCAST_LOG_INFO("server", "recording of '{}' finished: {} frames in {}", id, frames, path);
        } else {
          SPLATCAST_LOG_ERROR("server", "recording of '{}' could not be finished: {}", id, st.error().ToString());
        }
      }
    };
    steps.idle = [this] { return server_->Counters().sessions_open == 0; };
    SPLATCAST_LOG_INFO("server", "draining: refusing new connections, telling {} clients, finishing recordings",
                       server_->Counters().sessions_open);
    auto report = drainer_.Run(steps, std::chrono::seconds(config_.drain_timeout_s));
    SPLATCAST_LOG_INFO("server", "drained in {} ms{}", report.took.count(),
                       report.reached_idle ? "" : " (server.drain_timeout_s reached; the rest are cut off)");
    return report.reached_idle;
  }

  Status Reload(const ServerConfig& fresh) override {
    SPLATCAST_RETURN_IF_ERROR(fresh.Validate());
    auto secrets = LoadSecrets(fresh);
    if (!secrets) return Unexpected(secrets.error().WithContext("reload"));
    // Avatar sources first: files may have changed in place, so every Gaussian avatar is rebuilt.
    int rebuilt = 0;
    std::vector<std::string> failed;
    for (const auto& rc : fresh.rooms) {
      for (const auto& ac : rc.avatars) {
        auto it = avatars_.find(ac.id);
        if (it == avatars_.end() || (ac.source == "synthetic" && it->second->config.source == "synthetic")) continue;
        auto source = MakeFrameSource(ac, fresh);
        if (!source) {
          SPLATCAST_LOG_ERROR("server", "reload: avatar '{}' keeps its current source: {}", ac.id, source.error().ToString());
          failed.push_back(ac.id);
          continue;
        }
        it->second->pipeline->ReplaceSource(std::move(*source));
        ++rebuilt;
      }
    }
    ApplySecrets(fresh, std::move(*secrets));
    int rebound = ingest_ ? ApplyBindings(fresh) : 0;
    if (!SameUnreloadable(applied_, fresh)) {
      SPLATCAST_LOG_WARN("server", "reload: settings other than avatar files, mappers, tokens, keys and mocap bindings "
                                   "changed; they apply after a restart");
    }
    applied_ = fresh;
    SPLATCAST_LOG_INFO("server", "reload: {} avatar sources rebuilt, {} listener bindings changed, tokens and keys applied",
                       rebuilt, rebound);
    if (!failed.empty()) {
      return Unexpected(ErrorCode::kUnavailable, "reload: " + std::to_string(failed.size()) + " avatar(s) kept their old source");
    }
    return Ok();
  }

  // Mocap routing from `fresh` for listeners that exist; returns how many bindings changed.
  int ApplyBindings(const ServerConfig& fresh) {
    int changed = 0;
    for (const auto& nl : fresh.listeners) {
      auto old = std::find_if(applied_.listeners.begin(), applied_.listeners.end(), [&](const auto& l) { return l.name == nl.name; });
      if (old == applied_.listeners.end()) continue;  // a new listener needs a restart
      auto log_error = [&](const Status& st) {
        if (!st) SPLATCAST_LOG_ERROR("server", "reload: listener '{}': {}", nl.name, st.error().ToString());
        changed += st ? 1 : 0;
      };
      if (old->avatar != nl.avatar) log_error(ingest_->BindAvatar(nl.name, nl.avatar));
      if (old->allowed_senders != nl.allowed_senders) log_error(ingest_->SetAllowedSenders(nl.name, nl.allowed_senders));
      for (const auto& s : old->senders) {
        bool kept = std::any_of(nl.senders.begin(), nl.senders.end(), [&](const auto& n) { return n.sender == s.sender; });
        if (!kept) log_error(ingest_->BindSender(nl.name, s.sender, ""));
      }
      for (const auto& s : nl.senders) {
        if (std::find(old->senders.begin(), old->senders.end(), s) == old->senders.end()) {
          log_error(ingest_->BindSender(nl.name, s.sender, s.avatar));
        }
      }
    }
    return changed;
  }

  // Whether two configurations agree on everything Reload cannot apply.
  static bool SameUnreloadable(ServerConfig a, ServerConfig b) {
    for (ServerConfig* c : {&a, &b}) {
      c->token_key_file.clear();
      c->admin_token_file.clear();
      c->log_level.clear();
      for (auto& r : c->rooms) {
        r.token.clear();
        r.token_key_file.clear();
        for (auto& av : r.avatars) av.avatar_dir = av.model = av.mapper = "";
      }
      for (auto& l : c->listeners) {
        l.avatar.clear();
        l.allowed_senders.clear();
        l.senders.clear();
      }
    }
    return a == b;
  }

  int port() const override { return server_ ? server_->port() : 0; }
  bool tls() const override { return server_ && server_->tls(); }
  bool Failed() const override { return failed_.load(); }

  // ---------------------------------------------------------------- ingest, idle, recording
  Status StartIngest() {
    if (config_.listeners.empty()) return Ok();
    ingest::Options io;
    for (const auto& l : config_.listeners) {
      ingest::ListenerOptions lo;
      lo.name = l.name;
      auto proto = osc::ParseProtocol(l.protocol);
      if (!proto) {
        return Unexpected(ErrorCode::kInvalidArgument, "ingest.listeners '" + l.name + "': unknown protocol '" + l.protocol + "'");
      }
      lo.protocol = *proto;
      lo.address = l.address;
      lo.port = uint16_t(l.port);
      lo.avatar = l.avatar;
      lo.allowed_senders = l.allowed_senders;
      for (const auto& s : l.senders) lo.senders.push_back({s.sender, s.avatar});
      io.listeners.push_back(lo);
    }
    io.stats_log_interval_s = config_.stats_interval_s > 0 ? std::max(60, config_.stats_interval_s) : 0;
    auto ing = ingest::Ingest::Start(io);
    if (!ing) return Unexpected(ing.error());
    ingest_ = std::move(*ing);
    for (auto& [id, a] : avatars_) a->mailbox = ingest_->MailboxFor(id);
    ingest_->SetFrameObserver([this](const std::string& avatar, const arkit::BlendshapeFrame& frame) {
      auto it = avatars_.find(avatar);
      if (it == avatars_.end()) return;
      AvatarState& a = *it->second;
      a.last_phone_us.store(NowUs());
      std::lock_guard lock(a.rec_mutex);
      if (a.recorder) {
        if (auto st = a.recorder->Append(frame); !st) {
          SPLATCAST_LOG_ERROR("server", "recording '{}' stopped: {}", avatar, st.error().ToString());
          a.recorder.reset();
        }
      }
    });
    return Ok();
  }

  bool PhoneLive(const AvatarState& a) const {
    int64_t t = a.last_phone_us.load();
    return t > 0 && NowUs() - t < 1'000'000;
  }

  Status StartIdle(AvatarState& a) {
    std::vector<arkit::BlendshapeFrame> frames;
    if (a.config.idle == "builtin") {
      frames = IdleSequence();
    } else {
      auto seq = dataset::ReadSequence(a.config.idle);
      if (!seq) return Unexpected(seq.error().WithContext("avatar '" + a.config.id + "' idle"));
      frames = std::move(*seq);
    }
    AvatarState* ap = &a;
    a.idle = std::make_unique<Replayer>("idle", std::move(frames), true, a.mailbox, [this, ap] {
      std::lock_guard lock(ap->rec_mutex);  // a live phone or an explicit replay wins
      return PhoneLive(*ap) || (ap->replay && !ap->replay->finished());
    });
    return Ok();
  }

  int64_t RecordingLimitBytes() const { return int64_t(double(config_.recording_max_mb) * 1e6); }

  // Returns why no recording may start in recording.dir now, or "". Counts the files there and
  // remembers the bytes of those not being written, for the running recordings' budget.
  std::string CheckRecordingQuota() {
    std::vector<fs::path> active;
    for (auto& [id, a] : avatars_) {
      std::lock_guard lock(a->rec_mutex);
      if (a->recorder) active.push_back(a->recorder->path());
    }
    std::error_code ec;
    int64_t files = 0, other_bytes = 0;
    for (fs::directory_iterator it(config_.recording_dir, ec), end; !ec && it != end; it.increment(ec)) {
      if (!it->is_regular_file(ec)) continue;
      ++files;
      if (std::find(active.begin(), active.end(), it->path()) == active.end()) other_bytes += int64_t(it->file_size(ec));
    }
    if (ec) return "cannot list " + config_.recording_dir + ": " + ec.message();
    recording_other_bytes_.store(other_bytes);
    if (files >= config_.recording_max_files) {
      return "recording.max_files reached (" + std::to_string(files) + " files in " + config_.recording_dir + ")";
    }
    if (other_bytes >= RecordingLimitBytes()) {
      return fmt::format("recording.max_mb reached ({:.1f} MB in {})", double(other_bytes) / 1e6, config_.recording_dir);
    }
    return "";
  }

  // Stops every running recording once they (`running_bytes`) and the rest of recording.dir pass
  // recording.max_mb (housekeeping thread): the disk stays bounded, and what was recorded stays.
  void EnforceRecordingQuota(int64_t running_bytes) {
    if (recording_other_bytes_.load() + running_bytes < RecordingLimitBytes()) return;
    for (auto& [id, a] : avatars_) {
      std::string path;
      uint64_t frames = 0;
      StopRecording(*a, &path, &frames);
      if (path.empty()) continue;
      SPLATCAST_LOG_ERROR("server", "recording of '{}' stopped at recording.max_mb ({} MB): {} frames kept in {}",
                          id, config_.recording_max_mb, frames, path);
      AvatarChanged(*a);
    }
  }

  // Returns an error message, or "" on success. Caller holds no locks.
  std::string StartRecording(AvatarState& a, std::string* path_out) {
    if (!config_.recording_enabled) return "recording is disabled (recording.enabled)";
    if (drainer_.draining()) return "the server is shutting down";
    {
      std::lock_guard lock(a.rec_mutex);
      if (a.recorder) {
        *path_out = a.recorder->path().string();
        return "";
      }
    }
    std::error_code ec;
    fs::create_directories(config_.recording_dir, ec);
    if (std::string quota = CheckRecordingQuota(); !quota.empty()) return quota;
    char stamp[32];
    std::time_t now = std::time(nullptr);
    std::tm tm{};
    localtime_r(&now, &tm);
    std::strftime(stamp, sizeof(stamp), "%Y%m%d-%H%M%S", &tm);
    fs::path path = fs::path(config_.recording_dir) / (a.config.id + "-" + stamp + ".csv");
    for (int i = 2; fs::exists(path, ec); ++i) {
      path = fs::path(config_.recording_dir) / (a.config.id + "-" + stamp + "-" + std::to_string(i) + ".csv");
    }
    std::lock_guard lock(a.rec_mutex);
    if (a.recorder) {  // started meanwhile by another thread
      *path_out = a.recorder->path().string();
      return "";
    }
    dataset::RecordingWriter::Options wo;
    wo.flush_every_frames = config_.recording_flush_frames;
    auto w = dataset::RecordingWriter::Open(path, wo);
    if (!w) return w.error().ToString();
    a.recorder.emplace(std::move(*w));
    a.last_flush_us = NowUs();
    *path_out = path.string();
    SPLATCAST_LOG_INFO("server", "recording avatar '{}' to {}", a.config.id, path.string());
    return "";
  }

  void StopRecording(AvatarState& a, std::string* path_out, uint64_t* frames) {
    std::lock_guard lock(a.rec_mutex);
    if (!a.recorder) return;
    *path_out = a.recorder->path().string();
    *frames = uint64_t(a.recorder->frames_written());
    (void)a.recorder->Close();
    a.recorder.reset();
  }

  // ---------------------------------------------------------------- transport::Handler
  // The transport may call back before Init has stored server_ (it serves from inside Start);
  // that window is a few instructions long, so the service thread just waits it out.
  void AwaitStart() const {
    while (!ready_.load(std::memory_order_acquire)) std::this_thread::yield();
  }

  void OnOpen(SessionId id, const std::string& peer) override {
    AwaitStart();
    {
      std::lock_guard lock(mutex_);
      sessions_[id].peer = peer;
    }
    v1::ServerMessage m;
    auto* w = m.mutable_welcome();
    w->set_protocol_version(1);
    w->set_server_version("splatcast 0.1.0");
    w->set_session_id(id);
    w->set_server_time_us(NowUs());
    w->set_max_message_bytes(uint32_t(config_.max_message_bytes));
    SendTo(id, m);
  }

  void OnClose(SessionId id) override {
    std::lock_guard lock(mutex_);
    auto it = sessions_.find(id);
    if (it == sessions_.end()) return;
    LeaveRoomLocked(id, it->second);
    sessions_.erase(it);
  }

  void OnKeyframeNeeded(uint32_t stream_id) override {
    auto it = streams_.find(stream_id);  // immutable after Init
    if (it != streams_.end() && it->second.avatar->pipeline) it->second.avatar->pipeline->RequestKeyframe(stream_id);
  }

  std::optional<transport::HttpResponse> OnHttpGet(const std::string& path) override {
    transport::HttpResponse r;
    if (path == "/healthz") {
      r.status = failed_.load() ? 503 : 200;
      r.body = failed_.load() ? "failed\n" : "ok\n";
      return r;
    }
    AwaitStart();
    if (path == "/readyz") {
      // Ready while this pod can take another room: started, healthy, not draining, not full.
      bool draining = drainer_.draining();
      lifecycle::Load load = CurrentLoad();
      bool ready = !failed_.load() && lifecycle::CanAcceptRoom(Limits(), load, draining);
      r.status = ready ? 200 : 503;
      r.body = ready ? "ready\n"
                     : draining ? "not ready: draining\n"
                                : fmt::format("not ready: {:.2f} of capacity used\n", lifecycle::UsedRatio(Limits(), load));
      return r;
    }
    if (path == "/metrics") {
      r.content_type = "text/plain; version=0.0.4; charset=utf-8";
      r.body = Metrics() + lifecycle::CapacityMetrics(Limits(), CurrentLoad(), drainer_.draining());
      return r;
    }
    return std::nullopt;
  }

  void OnMessage(SessionId id, std::span<const uint8_t> data, bool binary) override {
    AwaitStart();
    v1::ClientMessage m;
    if (!binary) {
      ProtocolError(id, 0, v1::Error::CODE_BAD_MESSAGE, "text frames are not accepted: send binary ClientMessage protobufs", "text");
      return;
    }
    if (!m.ParseFromArray(data.data(), int(data.size()))) {
      ProtocolError(id, 0, v1::Error::CODE_BAD_MESSAGE, "undecodable ClientMessage (" + std::to_string(data.size()) + " bytes)", "parse");
      return;
    }
    uint32_t rid = m.request_id();
    switch (m.body_case()) {
      case v1::ClientMessage::kJoinRoom: return HandleJoin(id, rid, m.join_room());
      case v1::ClientMessage::kLeaveRoom: {
        std::lock_guard lock(mutex_);
        auto it = sessions_.find(id);
        if (it != sessions_.end()) LeaveRoomLocked(id, it->second);
        return;
      }
      case v1::ClientMessage::kSubscribe: return HandleSubscribe(id, rid, m.subscribe().stream_id(), true);
      case v1::ClientMessage::kUnsubscribe: return HandleSubscribe(id, rid, m.unsubscribe().stream_id(), false);
      case v1::ClientMessage::kSetCamera: return HandleCamera(id, rid, m.set_camera());
      case v1::ClientMessage::kSetBlendshapes:
        if (!RequireAdmin(id, rid, "set_blendshapes")) return;
        return HandleBlendshapes(id, rid, m.set_blendshapes());
      case v1::ClientMessage::kRequestKeyframe: {
        uint32_t s = m.request_keyframe().stream_id();
        bool ok;
        {
          std::lock_guard lock(mutex_);
          ok = sessions_.count(id) && sessions_[id].subscriptions.count(s);
        }
        if (!ok) return ProtocolError(id, rid, v1::Error::CODE_UNKNOWN_STREAM, "request_keyframe: not subscribed to stream " + std::to_string(s), "stream");
        OnKeyframeNeeded(s);
        return;
      }
      case v1::ClientMessage::kStartRecording:
        if (!RequireAdmin(id, rid, "start_recording")) return;
        return HandleRecording(id, rid, m.start_recording().avatar_id(), true);
      case v1::ClientMessage::kStopRecording:
        if (!RequireAdmin(id, rid, "stop_recording")) return;
        return HandleRecording(id, rid, m.stop_recording().avatar_id(), false);
      case v1::ClientMessage::kStartReplay:
        if (!RequireAdmin(id, rid, "start_replay")) return;
        return HandleReplay(id, rid, m.start_replay());
      case v1::ClientMessage::kBindSource: return HandleBindSource(id, rid, m.bind_source());
      case v1::ClientMessage::kStopReplay: {
        if (!RequireAdmin(id, rid, "stop_replay")) return;
        AvatarState* a = AvatarInSessionRoom(id, m.stop_replay().avatar_id());
        if (!a) return ProtocolError(id, rid, v1::Error::CODE_UNKNOWN_AVATAR, "stop_replay: avatar '" + m.stop_replay().avatar_id() + "' is not in your room", "avatar");
        std::unique_ptr<Replayer> old;
        {
          std::lock_guard lock(a->rec_mutex);
          old = std::move(a->replay);
        }
        return;
      }
      case v1::ClientMessage::kPing: {
        v1::ServerMessage r;
        r.set_request_id(rid);
        r.mutable_pong()->set_client_time_us(m.ping().client_time_us());
        r.mutable_pong()->set_server_time_us(NowUs());
        SendTo(id, r);
        return;
      }
      case v1::ClientMessage::kAck: {
        std::lock_guard lock(mutex_);
        auto it = sessions_.find(id);
        if (it != sessions_.end()) it->second.last_ack = m.ack().frame_id();
        return;
      }
      case v1::ClientMessage::BODY_NOT_SET:
        break;
    }
    ProtocolError(id, rid, v1::Error::CODE_BAD_MESSAGE, "empty or unknown ClientMessage body", "empty");
  }

  // ---------------------------------------------------------------- pipeline::ChunkSink
  void OnChunk(const pipeline::EncodedChunk& c) override {
    auto it = streams_.find(c.stream_id);
    if (it == streams_.end()) return;
    StreamState& s = it->second;
    std::vector<SessionId> subs;
    {
      std::lock_guard lock(mutex_);
      subs = s.subscribers;
    }
    s.avatar->render_time.Observe(c.render_us / 1e6);
    s.avatar->encode_time.Observe(c.encode_us / 1e6);
    if (subs.empty()) return;
    v1::ServerMessage m;
    auto* v = m.mutable_video_chunk();
    v->set_stream_id(c.stream_id);
    v->set_frame_id(c.frame_id);
    v->set_keyframe(c.keyframe);
    v->set_data(c.data->data(), c.data->size());
    v->set_mocap_capture_time_s(c.mocap_capture_time_s);
    v->set_mocap_receive_time_us(c.mocap_receive_time_us);
    v->set_mocap_sequence(c.mocap_sequence);
    v->set_render_start_us(c.render_start_us);
    v->set_render_us(c.render_us);
    v->set_encode_us(c.encode_us);
    int64_t now = NowUs();
    v->set_send_time_us(now);
    if (c.mocap_receive_time_us > 0 && s.codec == v1::CODEC_H264) {
      s.avatar->latency.Observe((now - c.mocap_receive_time_us) / 1e6);
    }
    auto out = std::make_shared<transport::OutMessage>();
    out->bytes.resize(m.ByteSizeLong());
    m.SerializeToArray(out->bytes.data(), int(out->bytes.size()));
    out->stream_id = c.stream_id;
    out->keyframe = c.keyframe;
    server_->SendToMany(subs, std::move(out));  // one serialisation, every subscriber
  }

 private:
  void SendTo(SessionId id, const v1::ServerMessage& m) {
    auto out = std::make_shared<transport::OutMessage>();
    out->bytes.resize(m.ByteSizeLong());
    m.SerializeToArray(out->bytes.data(), int(out->bytes.size()));
    if (server_) server_->Send(id, std::move(out));
  }

  void SendToIds(const std::vector<SessionId>& ids, const v1::ServerMessage& m) {
    if (ids.empty() || !server_) return;
    auto out = std::make_shared<transport::OutMessage>();
    out->bytes.resize(m.ByteSizeLong());
    m.SerializeToArray(out->bytes.data(), int(out->bytes.size()));
    server_->SendToMany(ids, std::move(out));
  }

  void SendError(SessionId id, uint32_t rid, v1::Error::Code code, const std::string& message) {
    v1::ServerMessage m;
    m.set_request_id(rid);
    m.mutable_error()->set_code(code);
    m.mutable_error()->set_message(message);
    SendTo(id, m);
  }

  // A request we refuse: reply, count, and close connections that keep doing it.
  void ProtocolError(SessionId id, uint32_t rid, v1::Error::Code code, const std::string& message, const std::string& reason) {
    bool close = false;
    {
      std::lock_guard lock(mutex_);
      ++protocol_errors_[reason];
      auto it = sessions_.find(id);
      if (it != sessions_.end()) close = ++it->second.protocol_errors > config_.max_protocol_errors;
    }
    SendError(id, rid, code, message);
    if (close && server_) server_->Close(id, 1008, "too many bad messages");
  }

  v1::RoomState RoomSnapshotLocked(const RoomState& room, v1::RoomState::Event event) {
    v1::RoomState rs;
    rs.set_room(room.config.id);
    rs.set_event(event);
    for (AvatarState* a : room.avatars) {
      auto* ai = rs.add_avatars();
      ai->set_avatar_id(a->config.id);
      ai->set_display_name(a->config.name);
      ai->set_mocap_live(a->pipeline && a->pipeline->MocapLive());
      {
        std::lock_guard lock(a->rec_mutex);
        ai->set_recording(a->recorder.has_value());
      }
      *ai->mutable_camera() = a->camera;
      ai->set_manual_override(a->pipeline && a->pipeline->HasOverride());
      for (uint32_t sid : {a->h264_stream, a->jpeg_stream}) {
        if (!sid) continue;
        auto* si = ai->add_streams();
        si->set_stream_id(sid);
        si->set_codec(streams_[sid].codec);
        si->set_width(uint32_t(config_.width));
        si->set_height(uint32_t(config_.height));
        si->set_fps(uint32_t(config_.fps));
      }
    }
    for (const auto& [vid, name] : room.viewers) {
      auto* vi = rs.add_viewers();
      vi->set_session_id(vid);
      vi->set_name(name);
    }
    return rs;
  }

  std::vector<SessionId> ViewerIdsLocked(const RoomState& room, SessionId except = 0) {
    std::vector<SessionId> ids;
    for (const auto& [vid, name] : room.viewers) {
      if (vid != except) ids.push_back(vid);
    }
    return ids;
  }

  void BroadcastRoomLocked(const RoomState& room, v1::RoomState::Event event, SessionId who, const std::string& who_name, SessionId except) {
    v1::ServerMessage m;
    *m.mutable_room_state() = RoomSnapshotLocked(room, event);
    if (who) {
      m.mutable_room_state()->mutable_viewer()->set_session_id(who);
      m.mutable_room_state()->mutable_viewer()->set_name(who_name);
    }
    SendToIds(ViewerIdsLocked(room, except), m);
  }

  void UnsubscribeLocked(SessionId id, SessionState& s, uint32_t stream_id) {
    if (!s.subscriptions.erase(stream_id)) return;
    StreamState& st = streams_[stream_id];
    st.subscribers.erase(std::remove(st.subscribers.begin(), st.subscribers.end(), id), st.subscribers.end());
    if (st.avatar->pipeline) st.avatar->pipeline->SetViewers(stream_id, int(st.subscribers.size()));
    if (server_) server_->ResetStream(id, stream_id);
  }

  void LeaveRoomLocked(SessionId id, SessionState& s) {
    if (s.room.empty()) return;
    for (uint32_t sid : std::vector<uint32_t>(s.subscriptions.begin(), s.subscriptions.end())) UnsubscribeLocked(id, s, sid);
    RoomState& room = *rooms_[s.room];
    room.viewers.erase(id);
    BroadcastRoomLocked(room, v1::RoomState::EVENT_VIEWER_LEFT, id, s.name, 0);
    s.room.clear();
  }

  Status SubscribeLocked(SessionId id, SessionState& s, uint32_t stream_id, uint32_t rid) {
    auto it = streams_.find(stream_id);
    if (it == streams_.end() || it->second.avatar->room != s.room) {
      return Unexpected(ErrorCode::kNotFound, "subscribe: stream " + std::to_string(stream_id) + " is not in room '" + s.room + "'");
    }
    if (s.subscriptions.count(stream_id)) return Ok();
    StreamState& st = it->second;
    server_->ResetStream(id, stream_id);  // the session starts at the next keyframe
    v1::ServerMessage m;
    m.set_request_id(rid);
    auto* c = m.mutable_stream_config();
    c->set_stream_id(stream_id);
    c->set_avatar_id(st.avatar->config.id);
    c->set_codec(st.codec);
    c->set_codec_string(st.avatar->pipeline->CodecString(stream_id));
    c->set_width(uint32_t(config_.width));
    c->set_height(uint32_t(config_.height));
    c->set_fps(uint32_t(config_.fps));
    SendTo(id, m);  // queued before any chunk of the stream
    s.subscriptions.insert(stream_id);
    st.subscribers.push_back(id);
    st.avatar->pipeline->SetViewers(stream_id, int(st.subscribers.size()));
    st.avatar->pipeline->RequestKeyframe(stream_id);
    return Ok();
  }

  void HandleJoin(SessionId id, uint32_t rid, const v1::JoinRoom& j) {
    bool close = false;
    {
      std::lock_guard lock(mutex_);
      auto sit = sessions_.find(id);
      if (sit == sessions_.end()) return;
      SessionState& s = sit->second;
      auto rit = rooms_.find(j.room());
      if (rit == rooms_.end()) {
        ++protocol_errors_["unknown_room"];
        close = ++s.protocol_errors > config_.max_protocol_errors;
        SendError(id, rid, v1::Error::CODE_UNKNOWN_ROOM, "join_room: no room '" + j.room().substr(0, 64) + "'");
      } else if (std::string why = JoinRefusalLocked(*rit->second, j.token()); !why.empty()) {
        ++protocol_errors_["bad_token"];
        close = ++s.bad_tokens > 5;
        SPLATCAST_LOG_INFO("server", "join to room '{}' from {} refused: {}", j.room(), s.peer, why);  // never the token
        SendError(id, rid, v1::Error::CODE_PERMISSION_DENIED, "join_room: room '" + j.room() + "': " + why);
      } else if (!j.admin_token().empty() && !admin_token_.empty() &&
                 !auth::ConstantTimeEqual(j.admin_token(), std::string_view(reinterpret_cast<const char*>(admin_token_.data()), admin_token_.size()))) {
        ++protocol_errors_["bad_admin_token"];
        close = ++s.bad_tokens > 5;
        SPLATCAST_LOG_INFO("server", "join to room '{}' from {} refused: wrong admin token", j.room(), s.peer);
        SendError(id, rid, v1::Error::CODE_PERMISSION_DENIED, "join_room: wrong admin token");
      } else {
        s.admin = admin_token_.empty() || !j.admin_token().empty();
        LeaveRoomLocked(id, s);
        RoomState& room = *rit->second;
        s.room = room.config.id;
        s.name = j.name().substr(0, 64);
        if (s.name.empty()) s.name = "viewer-" + std::to_string(id);
        room.viewers[id] = s.name;
        v1::ServerMessage m;
        m.set_request_id(rid);
        *m.mutable_room_state() = RoomSnapshotLocked(room, v1::RoomState::EVENT_SNAPSHOT);
        SendTo(id, m);
        BroadcastRoomLocked(room, v1::RoomState::EVENT_VIEWER_JOINED, id, s.name, id);
        if (j.auto_subscribe() != v1::CODEC_UNSPECIFIED) {
          for (AvatarState* a : room.avatars) {
            uint32_t sid = j.auto_subscribe() == v1::CODEC_JPEG ? a->jpeg_stream : a->h264_stream;
            if (sid) (void)SubscribeLocked(id, s, sid, rid);
          }
        }
      }
    }
    if (close && server_) server_->Close(id, 1008, "too many failed joins");
  }

  // "" when `token` opens the room, else why not (never quoting the token). A room opens with
  // its static token or a valid signed token; one with neither configured is open.
  std::string JoinRefusalLocked(const RoomState& room, const std::string& token) const {
    bool has_static = !room.config.token.empty();
    bool has_key = !room.token_key.empty();
    if (!has_static && !has_key) return "";
    if (token.empty()) return "this room needs a token";
    if (has_static && auth::ConstantTimeEqual(token, room.config.token)) return "";
    if (!has_key) return "bad token";
    auto claims = auth::VerifyToken(room.token_key, token, room.config.id, auth::UnixNow());
    return claims ? "" : claims.error().message;
  }

  // Control actions need the admin token when one is configured.
  bool RequireAdmin(SessionId id, uint32_t rid, const std::string& action) {
    bool ok;
    {
      std::lock_guard lock(mutex_);
      auto it = sessions_.find(id);
      ok = admin_token_.empty() || (it != sessions_.end() && it->second.admin);
    }
    if (!ok) ProtocolError(id, rid, v1::Error::CODE_PERMISSION_DENIED, action + ": needs the admin token (JoinRoom.admin_token)", "not_admin");
    return ok;
  }

  void HandleBindSource(SessionId id, uint32_t rid, const v1::BindSource& b) {
    if (!RequireAdmin(id, rid, "bind_source")) return;
    if (!ingest_) return SendError(id, rid, v1::Error::CODE_UNAVAILABLE, "bind_source: no mocap listeners configured");
    if (!b.avatar_id().empty() && !avatars_.count(b.avatar_id())) {
      return ProtocolError(id, rid, v1::Error::CODE_UNKNOWN_AVATAR, "bind_source: no avatar '" + b.avatar_id().substr(0, 64) + "'", "avatar");
    }
    Status st = b.sender().empty() ? ingest_->BindAvatar(b.listener(), b.avatar_id())
                                   : ingest_->BindSender(b.listener(), b.sender(), b.avatar_id());
    if (!st) return ProtocolError(id, rid, v1::Error::CODE_INVALID_ARGUMENT, "bind_source: " + st.error().message, "argument");
    SPLATCAST_LOG_INFO("server", "listener '{}'{} now drives {}", b.listener(), b.sender().empty() ? "" : " sender " + b.sender(),
                       b.avatar_id().empty() ? "nothing" : "'" + b.avatar_id() + "'");
    v1::ServerMessage m;
    m.set_request_id(rid);
    auto* r = m.mutable_source_bound();
    r->set_listener(b.listener());
    r->set_sender(b.sender());
    r->set_avatar_id(b.avatar_id());
    SendTo(id, m);
  }

  void HandleSubscribe(SessionId id, uint32_t rid, uint32_t stream_id, bool subscribe) {
    std::string error;
    {
      std::lock_guard lock(mutex_);
      auto sit = sessions_.find(id);
      if (sit == sessions_.end()) return;
      SessionState& s = sit->second;
      if (s.room.empty()) {
        error = "subscribe: join a room first";
      } else if (subscribe) {
        if (auto st = SubscribeLocked(id, s, stream_id, rid); !st) error = st.error().message;
      } else {
        UnsubscribeLocked(id, s, stream_id);
      }
    }
    if (!error.empty()) ProtocolError(id, rid, v1::Error::CODE_UNKNOWN_STREAM, error, "stream");
  }

  AvatarState* AvatarInSessionRoom(SessionId id, const std::string& avatar_id) {
    std::lock_guard lock(mutex_);
    auto sit = sessions_.find(id);
    auto ait = avatars_.find(avatar_id);
    if (sit == sessions_.end() || ait == avatars_.end() || sit->second.room.empty() || ait->second->room != sit->second.room) return nullptr;
    return ait->second.get();
  }

  void AvatarChanged(AvatarState& a) {
    std::lock_guard lock(mutex_);
    BroadcastRoomLocked(*rooms_[a.room], v1::RoomState::EVENT_AVATAR_CHANGED, 0, "", 0);
  }

  void HandleCamera(SessionId id, uint32_t rid, const v1::SetCamera& c) {
    AvatarState* a = AvatarInSessionRoom(id, c.avatar_id());
    if (!a) return ProtocolError(id, rid, v1::Error::CODE_UNKNOWN_AVATAR, "set_camera: avatar '" + c.avatar_id().substr(0, 64) + "' is not in your room", "avatar");
    const auto& cam = c.camera();
    auto finite = [](float v) { return std::isfinite(v); };
    if (!finite(cam.yaw_deg()) || !finite(cam.pitch_deg()) || !finite(cam.distance()) || !finite(cam.fov_deg()) ||
        std::fabs(cam.yaw_deg()) > 360 || std::fabs(cam.pitch_deg()) > 89 || cam.distance() < 0 || cam.distance() > 10 ||
        cam.fov_deg() < 0 || cam.fov_deg() > 120 || (cam.fov_deg() > 0 && cam.fov_deg() < 5)) {
      return ProtocolError(id, rid, v1::Error::CODE_INVALID_ARGUMENT,
                           "set_camera: need |yaw| <= 360, |pitch| <= 89, distance 0..10 m, fov 0 or 5..120 degrees", "argument");
    }
    pipeline::ViewParams v{cam.yaw_deg(), cam.pitch_deg(), cam.distance(), cam.fov_deg()};
    a->pipeline->SetView(v);
    {
      std::lock_guard lock(mutex_);
      a->camera = cam;
    }
    AvatarChanged(*a);
  }

  void HandleBlendshapes(SessionId id, uint32_t rid, const v1::SetBlendshapes& b) {
    AvatarState* a = AvatarInSessionRoom(id, b.avatar_id());
    if (!a) return ProtocolError(id, rid, v1::Error::CODE_UNKNOWN_AVATAR, "set_blendshapes: avatar '" + b.avatar_id().substr(0, 64) + "' is not in your room", "avatar");
    if (!b.override()) {
      a->pipeline->SetOverride(std::nullopt);
      AvatarChanged(*a);
      return;
    }
    arkit::BlendshapeFrame f;
    {
      std::lock_guard lock(a->rec_mutex);
      f = a->override_frame;
    }
    for (const auto& [name, value] : b.weights().weights()) {
      auto idx = arkit::IndexOf(name);
      if (!idx) return ProtocolError(id, rid, v1::Error::CODE_INVALID_ARGUMENT, "set_blendshapes: unknown blendshape '" + name.substr(0, 64) + "'", "argument");
      if (!std::isfinite(value)) return ProtocolError(id, rid, v1::Error::CODE_INVALID_ARGUMENT, "set_blendshapes: '" + name + "' is not a finite number", "argument");
      f.weights[*idx] = std::clamp(value, 0.f, 1.f);
    }
    if (b.weights().head_rotation_size() > 0) {
      if (b.weights().head_rotation_size() != 3) return ProtocolError(id, rid, v1::Error::CODE_INVALID_ARGUMENT, "set_blendshapes: head_rotation needs 3 values", "argument");
      for (int i = 0; i < 3; ++i) {
        float v = b.weights().head_rotation(i);
        if (!std::isfinite(v) || std::fabs(v) > 3.2f) return ProtocolError(id, rid, v1::Error::CODE_INVALID_ARGUMENT, "set_blendshapes: head_rotation outside +-pi", "argument");
        f.head_rotation[size_t(i)] = v;
      }
      f.has_head_rotation = true;
    }
    {
      std::lock_guard lock(a->rec_mutex);
      a->override_frame = f;
    }
    bool was = a->pipeline->HasOverride();
    a->pipeline->SetOverride(f);
    if (!was) AvatarChanged(*a);
  }

  void HandleRecording(SessionId id, uint32_t rid, const std::string& avatar_id, bool start) {
    std::vector<AvatarState*> targets;
    {
      std::lock_guard lock(mutex_);
      auto sit = sessions_.find(id);
      if (sit == sessions_.end()) return;
      if (sit->second.room.empty()) {
        SendError(id, rid, v1::Error::CODE_NOT_IN_ROOM, "recording: join a room first");
        return;
      }
      for (AvatarState* a : rooms_[sit->second.room]->avatars) {
        if (avatar_id.empty() || a->config.id == avatar_id) targets.push_back(a);
      }
    }
    if (targets.empty()) return ProtocolError(id, rid, v1::Error::CODE_UNKNOWN_AVATAR, "recording: avatar '" + avatar_id.substr(0, 64) + "' is not in your room", "avatar");
    for (AvatarState* a : targets) {
      v1::ServerMessage m;
      m.set_request_id(rid);
      auto* rs = m.mutable_recording_status();
      rs->set_avatar_id(a->config.id);
      std::string path;
      if (start) {
        std::string err = StartRecording(*a, &path);
        if (!err.empty()) {
          SendError(id, rid, v1::Error::CODE_UNAVAILABLE, "start_recording: " + err);
          continue;
        }
        rs->set_active(true);
      } else {
        uint64_t frames = 0;
        StopRecording(*a, &path, &frames);
        rs->set_frames_written(frames);
      }
      rs->set_path(path);
      SendTo(id, m);
      AvatarChanged(*a);
    }
  }

  void HandleReplay(SessionId id, uint32_t rid, const v1::StartReplay& r) {
    AvatarState* a = AvatarInSessionRoom(id, r.avatar_id());
    if (!a) return ProtocolError(id, rid, v1::Error::CODE_UNKNOWN_AVATAR, "start_replay: avatar '" + r.avatar_id().substr(0, 64) + "' is not in your room", "avatar");
    if (!config_.recording_enabled) return SendError(id, rid, v1::Error::CODE_UNAVAILABLE, "start_replay: recordings are disabled (recording.enabled)");
    // Only plain file names inside recording.dir: no paths from the network.
    const std::string& name = r.recording();
    fs::path file = fs::path(name).filename();
    if (name.empty() || file.string() != name || name == "." || name == "..") {
      return ProtocolError(id, rid, v1::Error::CODE_INVALID_ARGUMENT, "start_replay: recording must be a file name in the recording directory", "argument");
    }
    auto frames = dataset::ReadSequence(fs::path(config_.recording_dir) / file);
    if (!frames) return SendError(id, rid, v1::Error::CODE_INVALID_ARGUMENT, "start_replay: " + frames.error().message);
    AvatarState* ap = a;
    auto replayer = std::make_unique<Replayer>(name, std::move(*frames), r.loop(), a->mailbox, [this, ap] { return PhoneLive(*ap); });
    std::unique_ptr<Replayer> old;
    {
      std::lock_guard lock(a->rec_mutex);
      old = std::move(a->replay);
      a->replay = std::move(replayer);
    }
  }

  // ---------------------------------------------------------------- housekeeping, stats
  void Housekeeping() {
    int64_t last_stats = NowUs(), last_client_stats = NowUs();
    while (!stop_.load()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      int64_t now = NowUs();
      int64_t recording_bytes = 0;
      for (auto& [id, a] : avatars_) {
        {
          std::lock_guard lock(a->rec_mutex);
          if (a->recorder && now - a->last_flush_us > 500'000) {  // at most 0.5 s lost on a crash
            (void)a->recorder->Flush();
            a->last_flush_us = now;
          }
          if (a->recorder) recording_bytes += a->recorder->bytes_written();
        }
        bool live = a->pipeline->MocapLive();
        if (live != a->live_reported) {
          a->live_reported = live;
          AvatarChanged(*a);
        }
      }
      EnforceRecordingQuota(recording_bytes);
      if (config_.client_stats_interval_s > 0 && now - last_client_stats > int64_t(config_.client_stats_interval_s) * 1'000'000) {
        last_client_stats = now;
        SendClientStats();
      }
      if (config_.stats_interval_s > 0 && now - last_stats > int64_t(config_.stats_interval_s) * 1'000'000) {
        last_stats = now;
        LogStats();
      }
    }
  }

  void SendClientStats() {
    std::vector<std::pair<SessionId, SessionState>> sessions;
    {
      std::lock_guard lock(mutex_);
      for (const auto& [id, s] : sessions_) {
        if (!s.room.empty()) sessions.emplace_back(id, s);
      }
    }
    for (const auto& [id, s] : sessions) {
      auto st = server_->Stats(id);
      if (!st) continue;
      v1::ServerMessage m;
      auto* x = m.mutable_stats();
      x->set_frames_sent(st->video_frames_sent);
      x->set_frames_dropped(st->video_frames_dropped);
      x->set_bytes_sent(st->bytes_sent);
      x->set_queue_bytes(uint32_t(st->queue_bytes));
      x->set_rtt_us(s.rtt_us);
      x->set_last_acked_frame_id(s.last_ack);
      float fps = 0;
      for (auto& [aid, a] : avatars_) {
        if (a->room == s.room) fps += float(FpsOf(*a));
      }
      x->set_server_fps(fps);
      SendTo(id, m);
    }
  }

  double FpsOf(AvatarState& a) {
    auto st = a.pipeline->Stats();
    int64_t now = NowUs();
    std::lock_guard lock(fps_mutex_);
    auto& [t, n, fps] = fps_[a.config.id];
    if (t == 0 || now - t >= 1'000'000) {
      if (t) fps = double(st.frames_rendered - n) * 1e6 / double(now - t);
      t = now;
      n = st.frames_rendered;
    }
    return fps;
  }

  void LogStats() override {
    std::string line;
    size_t viewers = 0;
    {
      std::lock_guard lock(mutex_);
      for (const auto& [rid, r] : rooms_) viewers += r->viewers.size();
    }
    auto tc = server_->Counters();
    for (auto& [id, a] : avatars_) {
      auto st = a->pipeline->Stats();
      double avg_render = st.frames_rendered ? st.render_ms_total / double(st.frames_rendered) : 0;
      uint64_t frames = 0;
      double enc_ms = 0;
      for (const auto& s : st.streams) {
        frames += s.frames_encoded;
        enc_ms += s.encode_ms_total;
      }
      line += fmt::format(" {}:{}{} render {:.1f}ms enc {:.1f}ms p50/p99 {:.0f}/{:.0f}ms;", id, st.frames_rendered,
                          st.mocap_live ? "(live)" : "", avg_render, frames ? enc_ms / double(frames) : 0.0,
                          a->latency.Quantile(0.5) * 1000, a->latency.Quantile(0.99) * 1000);
    }
    uint64_t datagrams = 0, errors = 0;
    if (ingest_) {
      for (const auto& l : ingest_->Stats()) {
        datagrams += l.datagrams;
        errors += l.parse_errors + l.unknown_senders + l.rate_limited;
      }
    }
    SPLATCAST_LOG_INFO("stats", "{} clients, {} viewers; frames{} tx {:.1f} MB, lag drops {}, stalled {}; ingest {} datagrams, {} rejected",
                       tc.sessions_open, viewers, line, tc.bytes_out / 1e6, tc.video_frames_dropped,
                       tc.sessions_dropped_stalled, datagrams, errors);
  }

  std::string Metrics() {
    std::string o;
    auto tc = server_->Counters();
    auto counter = [&](const char* name, const char* help, double v) {
      WriteHeader(name, "counter", help, &o);
      WriteMetric(name, "", v, &o);
    };
    auto gauge = [&](const char* name, const char* help, double v) {
      WriteHeader(name, "gauge", help, &o);
      WriteMetric(name, "", v, &o);
    };
    gauge("splatcast_up", "1 while the server runs", failed_.load() ? 0 : 1);
    gauge("splatcast_clients", "open WebSocket connections", double(tc.sessions_open));
    counter("splatcast_clients_total", "WebSocket connections accepted", double(tc.sessions_total));
    counter("splatcast_clients_rejected_total", "connections refused (server full)", double(tc.sessions_rejected));
    WriteHeader("splatcast_clients_dropped_total", "counter", "connections dropped by the server", &o);
    WriteMetric("splatcast_clients_dropped_total", "reason=\"stalled\"", double(tc.sessions_dropped_stalled), &o);
    WriteMetric("splatcast_clients_dropped_total", "reason=\"control_overflow\"", double(tc.sessions_dropped_control_overflow), &o);
    WriteMetric("splatcast_clients_dropped_total", "reason=\"oversized_message\"", double(tc.oversized_messages), &o);
    counter("splatcast_ws_messages_in_total", "client messages received", double(tc.messages_in));
    counter("splatcast_ws_bytes_out_total", "bytes sent to clients", double(tc.bytes_out));
    counter("splatcast_video_frames_sent_total", "video frames delivered (all clients)", double(tc.video_frames_out));
    counter("splatcast_video_frames_dropped_total", "video frames skipped for lagging clients", double(tc.video_frames_dropped));
    gauge("splatcast_queue_bytes", "bytes queued for all clients", double(tc.queued_bytes));
    gauge("splatcast_queue_bytes_max", "the deepest client queue, bytes", double(tc.max_session_queue_bytes));
    counter("splatcast_http_requests_total", "HTTP requests", double(tc.http_requests));
    {
      std::lock_guard lock(mutex_);
      WriteHeader("splatcast_protocol_errors_total", "counter", "client requests refused, by reason", &o);
      for (const auto& [reason, n] : protocol_errors_) WriteMetric("splatcast_protocol_errors_total", "reason=\"" + reason + "\"", double(n), &o);
      WriteHeader("splatcast_room_viewers", "gauge", "viewers per room", &o);
      for (const auto& [rid, r] : rooms_) WriteMetric("splatcast_room_viewers", "room=\"" + EscapeLabel(rid) + "\"", double(r->viewers.size()), &o);
    }
    WriteHeader("splatcast_frames_rendered_total", "counter", "frames rendered per avatar", &o);
    std::string skipped, encoded, keyframes, live, latency, render, encode_h, recording;
    for (auto& [id, a] : avatars_) {
      auto st = a->pipeline->Stats();
      std::string l = "avatar=\"" + EscapeLabel(id) + "\"";
      WriteMetric("splatcast_frames_rendered_total", l, double(st.frames_rendered), &o);
      WriteMetric("splatcast_ticks_unwatched_total", l, double(st.ticks_skipped), &skipped);
      WriteMetric("splatcast_mocap_live", l, st.mocap_live ? 1 : 0, &live);
      for (const auto& s : st.streams) {
        std::string sl = l + ",stream=\"" + std::to_string(s.stream_id) + "\",codec=\"" + encode::ToString(s.codec) + "\"";
        WriteMetric("splatcast_frames_encoded_total", sl, double(s.frames_encoded), &encoded);
        WriteMetric("splatcast_keyframes_total", sl, double(s.keyframes), &keyframes);
      }
      a->latency.Write("splatcast_mocap_to_send_seconds", "", l, &latency);
      a->render_time.Write("splatcast_render_seconds", "", l, &render);
      a->encode_time.Write("splatcast_encode_seconds", "", l, &encode_h);
      std::lock_guard lock(a->rec_mutex);
      WriteMetric("splatcast_recording_frames", l, a->recorder ? double(a->recorder->frames_written()) : 0, &recording);
    }
    WriteHeader("splatcast_ticks_unwatched_total", "counter", "frame periods skipped because nobody watched", &o);
    o += skipped;
    WriteHeader("splatcast_mocap_live", "gauge", "1 while mocap drove the avatar within the last second", &o);
    o += live;
    WriteHeader("splatcast_frames_encoded_total", "counter", "frames encoded per stream", &o);
    o += encoded;
    WriteHeader("splatcast_keyframes_total", "counter", "IDR/JPEG keyframes per stream", &o);
    o += keyframes;
    WriteHeader("splatcast_mocap_to_send_seconds", "histogram", "mocap packet arrival to chunk handed to the transport", &o);
    o += latency;
    WriteHeader("splatcast_render_seconds", "histogram", "mapper + FLAME + binding + render time per frame", &o);
    o += render;
    WriteHeader("splatcast_encode_seconds", "histogram", "encode time per frame and stream", &o);
    o += encode_h;
    WriteHeader("splatcast_recording_frames", "gauge", "frames written to the active recording", &o);
    o += recording;
    if (ingest_) {
      std::string datagrams, msgs, errors, frames;
      for (const auto& l : ingest_->Stats()) {
        std::string lab = "listener=\"" + EscapeLabel(l.name) + "\",protocol=\"" + std::string(osc::ToString(l.protocol)) + "\"";
        WriteMetric("splatcast_ingest_datagrams_total", lab, double(l.datagrams), &datagrams);
        for (int k = 0; k < osc::kNumMessageKinds; ++k) {
          if (l.messages[size_t(k)] == 0) continue;
          WriteMetric("splatcast_ingest_messages_total", lab + ",kind=\"" + std::string(osc::ToString(osc::MessageKind(k))) + "\"", double(l.messages[size_t(k)]), &msgs);
        }
        WriteMetric("splatcast_ingest_errors_total", lab + ",reason=\"parse\"", double(l.parse_errors), &errors);
        WriteMetric("splatcast_ingest_errors_total", lab + ",reason=\"unknown_sender\"", double(l.unknown_senders), &errors);
        WriteMetric("splatcast_ingest_errors_total", lab + ",reason=\"rate_limited\"", double(l.rate_limited), &errors);
        WriteMetric("splatcast_ingest_frames_total", lab, double(l.frames_committed), &frames);
      }
      WriteHeader("splatcast_ingest_datagrams_total", "counter", "UDP datagrams received", &o);
      o += datagrams;
      WriteHeader("splatcast_ingest_messages_total", "counter", "mocap messages decoded, by kind", &o);
      o += msgs;
      WriteHeader("splatcast_ingest_errors_total", "counter", "datagrams rejected, by reason", &o);
      o += errors;
      WriteHeader("splatcast_ingest_frames_total", "counter", "mocap frames committed", &o);
      o += frames;
    }
    return o;
  }

  ServerConfig config_;
  DaemonOptions options_;
  std::unique_ptr<ingest::Ingest> ingest_;
  std::map<std::string, std::unique_ptr<AvatarState>> avatars_;  // immutable after Init
  std::map<uint32_t, StreamState> streams_;                       // keys immutable after Init
  std::map<std::string, std::unique_ptr<RoomState>> rooms_;       // keys immutable after Init
  std::unique_ptr<transport::WebSocketServer> server_;

  std::mutex mutex_;  // sessions_, room viewers, stream subscribers, cameras, protocol_errors_
  std::map<SessionId, SessionState> sessions_;
  std::map<std::string, uint64_t> protocol_errors_;
  std::mutex fps_mutex_;
  std::map<std::string, std::tuple<int64_t, uint64_t, double>> fps_;

  std::vector<uint8_t> admin_token_;  // under mutex_; empty = control actions are open
  ServerConfig applied_;              // the configuration last applied (main thread: Init, Reload)
  lifecycle::Drainer drainer_;

  std::atomic<bool> ready_{false};
  std::atomic<int64_t> recording_other_bytes_{0};  // recording.dir minus the running recordings
  std::atomic<bool> failed_{false};
  std::atomic<bool> stop_{false};
  std::thread housekeeping_;
};

}  // namespace

Result<std::unique_ptr<Daemon>> Daemon::Start(const ServerConfig& config, const DaemonOptions& options) {
  // libprotobuf logs one stderr line for every string field with invalid UTF-8 it is asked to
  // parse: from untrusted clients that is a log flood at message rate. The parse still fails and
  // is counted (splatcast_protocol_errors_total{reason="parse"}); keep only fatal lines.
  google::protobuf::SetLogHandler([](google::protobuf::LogLevel level, const char* file, int line,
                                     const std::string& message) {
    if (level >= google::protobuf::LOGLEVEL_FATAL) {
      SPLATCAST_LOG_ERROR("protobuf", "{}:{}: {}", file, line, message);
    }
  });
  SPLATCAST_RETURN_IF_ERROR(config.Validate());
  auto d = std::make_unique<DaemonImpl>(config, options);
  SPLATCAST_RETURN_IF_ERROR(d->Init());
  return std::unique_ptr<Daemon>(std::move(d));
}

}  // namespace splatcast::server
