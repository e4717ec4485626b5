#include "daemon.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include <google/protobuf/stubs/logging.h>

#include <splatcast/arkit/blendshapes.h>
#include <splatcast/core/log.h>
#include <splatcast/core/text.h>
#include <splatcast/ingest/ingest.h>
#include <splatcast/lifecycle/lifecycle.h>
#include <splatcast/osc/mocap.h>
#include <splatcast/pipeline/avatar_pipeline.h>
#include <splatcast/rooms/room_model.h>
#include <splatcast/transport/websocket_server.h>

#include "frame_sources.h"
#include "metrics.h"
#include "mocap_status.h"
#include "phone_setup.h"
#include "protocol.h"
#include "recordings.h"
#include "secrets.h"

namespace splatcast::server {
namespace {

using transport::SessionId;

int64_t NowUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

struct AvatarState {
  AvatarConfig config;
  std::string room;
  std::shared_ptr<pipeline::Mailbox> mailbox;
  std::unique_ptr<pipeline::AvatarPipeline> pipeline;
  uint32_t h264_stream = 0;
  uint32_t jpeg_stream = 0;
  std::mutex override_mutex;
  arkit::BlendshapeFrame override_frame;  // the manual weights, updated slider by slider
  Histogram latency{LatencyBuckets()};    // mocap receive -> handed to transport
  Histogram render_time{LatencyBuckets()};
  Histogram encode_time{LatencyBuckets()};
};

struct StreamState {
  AvatarState* avatar = nullptr;
  v1::Codec codec = v1::CODEC_H264;
};

rooms::Limits LimitsOf(const ServerConfig& c) {
  rooms::Limits l;
  l.messages = {c.rate_messages_per_s, c.rate_messages_burst};
  l.state = {c.rate_state_per_s, c.rate_state_burst};
  l.manual = {c.rate_manual_per_s, c.rate_manual_burst};
  l.keyframe = {c.rate_keyframe_per_s, c.rate_keyframe_burst};
  l.ping = {c.rate_ping_per_s, c.rate_ping_burst};
  l.audio = {c.rate_audio_per_s, c.rate_audio_burst};
  l.abuse = {c.rate_abuse_per_s, c.rate_abuse_burst};
  l.join_timeout_us = int64_t(c.join_timeout_s) * 1'000'000;
  l.room_state_interval_us = int64_t(c.room_state_interval_ms) * 1000;
  l.max_protocol_errors = c.max_protocol_errors;
  return l;
}

// The composition root: builds ingest, recordings, one pipeline per avatar, the session layer and
// the WebSocket server, and routes between them. Decisions about sessions live in rooms::.
class DaemonImpl final : public Daemon,
                         public transport::Handler,
                         public pipeline::ChunkSink,
                         public rooms::RoomEvents {
 public:
  DaemonImpl(const ServerConfig& config, const DaemonOptions& options) : config_(config), options_(options) {}

  // Shutdown order: housekeeping, ingest, replays and the replay loader, pipelines (no more
  // OnChunk), the transport (closing sessions calls back into the room model), recordings, and
  // last the pipelines.
  ~DaemonImpl() override {
    stop_.store(true);
    if (housekeeping_.joinable()) housekeeping_.join();
    if (ingest_) ingest_->Stop();
    if (recordings_) recordings_->Shutdown();
    for (auto& [id, a] : avatars_) {
      if (a->pipeline) a->pipeline->Stop();
    }
    server_.reset();
    recordings_.reset();
    for (auto& [id, a] : avatars_) a->pipeline.reset();
  }

  Status Init() {
    RecordingOptions ro;
    ro.enabled = config_.recording_enabled;
    ro.dir = config_.recording_dir;
    ro.flush_frames = config_.recording_flush_frames;
    ro.max_bytes = int64_t(double(config_.recording_max_mb) * 1e6);
    ro.max_files = config_.recording_max_files;
    ro.max_replay_bytes = int64_t(double(config_.recording_max_replay_mb) * 1e6);
    recordings_ = std::make_unique<Recordings>(ro);
    uint32_t next_stream = 1;
    std::vector<rooms::RoomDef> room_defs;
    for (const auto& rc : config_.rooms) {
      rooms::RoomDef rd{rc.id, {}, rc.voice};
      for (const auto& ac : rc.avatars) {
        auto a = std::make_unique<AvatarState>();
        a->config = ac;
        a->room = rc.id;
        a->h264_stream = next_stream++;
        if (config_.jpeg) a->jpeg_stream = next_stream++;
        rooms::AvatarDef ad{ac.id, ac.name, {{a->h264_stream, rooms::Codec::kH264}}, {}};  // camera below
        // The effective camera, so a client zooms from what it sees (0 would mean "default").
        ad.camera.distance = DefaultDistance(ac);
        ad.camera.fov_deg = kDefaultFovDeg;
        streams_[a->h264_stream] = {a.get(), v1::CODEC_H264};
        if (a->jpeg_stream) {
          ad.streams.push_back({a->jpeg_stream, rooms::Codec::kJpeg});
          streams_[a->jpeg_stream] = {a.get(), v1::CODEC_JPEG};
        }
        rd.avatars.push_back(std::move(ad));
        avatars_[ac.id] = std::move(a);
      }
      room_defs.push_back(std::move(rd));
    }
    rooms_ = std::make_unique<rooms::RoomModel>(LimitsOf(config_), std::move(room_defs), this);
    SPLATCAST_RETURN_IF_ERROR(StartIngest());
    mocap_status_ = std::make_unique<MocapStatusBuilder>(config_, LanAddresses(), recordings_.get());
    if (ingest_) mocap_status_->Refresh(ingest_->Stats(), NowUs());
    for (auto& [id, a] : avatars_) {
      if (!a->mailbox) a->mailbox = std::make_shared<pipeline::Mailbox>();
      recordings_->AddAvatar(id, a->mailbox);
      SPLATCAST_RETURN_IF_ERROR(StartPipeline(*a));
      if (!a->config.idle.empty()) SPLATCAST_RETURN_IF_ERROR(recordings_->StartIdle(id, a->config.idle));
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
    so.max_sessions_per_ip = config_.max_connections_per_ip;
    so.allowed_origins = config_.allowed_origins;
    auto server = transport::WebSocketServer::Start(so, this);
    if (!server) return Unexpected(server.error());
    server_ = std::move(*server);
    ready_.store(true, std::memory_order_release);
    housekeeping_ = std::thread([this] { Housekeeping(); });
    return Ok();
  }

  Status StartPipeline(AvatarState& a) {
    auto source = MakeFrameSource(a.config, config_);
    if (!source && options_.demo) {
      SPLATCAST_LOG_WARN("server", "{}; using the synthetic test pattern instead", source.error().message);
      AvatarConfig synthetic = a.config;
      synthetic.source = "synthetic";
      source = MakeFrameSource(synthetic, config_);
    }
    if (!source) return Unexpected(source.error());
    pipeline::PipelineOptions po;
    po.avatar_id = a.config.id;
    po.fps = config_.fps;
    po.width = config_.width;
    po.height = config_.height;
    po.smoothing = config_.smoothing;
    po.one_euro.min_cutoff_hz = config_.smoothing_min_cutoff;
    po.one_euro.beta = config_.smoothing_beta;
    po.min_idr_interval_ms = config_.min_idr_interval_ms;
    std::vector<pipeline::StreamSpec> specs(1);
    specs[0].stream_id = a.h264_stream;
    specs[0].encoder.codec = encode::Codec::kH264;
    specs[0].encoder.bitrate_kbps = config_.bitrate_kbps;
    specs[0].encoder.vbv_frames = config_.vbv_frames;
    specs[0].encoder.threads = config_.encode_threads;
    if (a.jpeg_stream) {
      pipeline::StreamSpec jpeg;
      jpeg.stream_id = a.jpeg_stream;
      jpeg.encoder.codec = encode::Codec::kJpeg;
      jpeg.encoder.jpeg_quality = config_.jpeg_quality;
      specs.push_back(jpeg);
    }
    auto p = pipeline::AvatarPipeline::Start(po, std::move(*source), specs, a.mailbox, this);
    if (!p) return Unexpected(p.error());
    a.pipeline = std::move(*p);
    pipeline::ViewParams view;
    view.distance = a.config.camera_distance;
    a.pipeline->SetView(view);
    return Ok();
  }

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
      recordings_->OnPhoneFrame(avatar, frame, NowUs());
    });
    return Ok();
  }

  // ---------------------------------------------------------------- secrets, draining, reload
  void ApplySecrets(const ServerConfig& c, rooms::Secrets secrets) {
    if (secrets.admin_token.empty() && c.recording_enabled) {
      SPLATCAST_LOG_WARN("server", "no admin token (server.admin_token_file): every viewer may record, replay and set "
                                   "blendshapes; recordings are capped at recording.max_files and recording.max_mb");
    }
    rooms_->ApplySecrets(std::move(secrets), NowUs());
  }

  lifecycle::CapacityLimits Limits() const {
    return {config_.max_sessions, config_.max_active_rooms, double(config_.ready_below)};
  }

  lifecycle::Load CurrentLoad() {
    lifecycle::Load load;
    load.sessions = int(server_->Counters().sessions_open);
    for (const auto& [room, viewers] : rooms_->ViewersPerRoom()) load.active_rooms += viewers ? 1 : 0;
    return load;
  }

  bool Drain() override {
    lifecycle::DrainSteps steps;
    steps.stop_accepting = [this] {
      server_->StopAccepting();
      recordings_->RefuseNewRecordings();
    };
    steps.notify_clients = [this] {
      std::vector<SessionId> ids = rooms_->Sessions();
      auto m = ErrorMessage(0, v1::Error::CODE_SHUTTING_DOWN,
                            "the server is shutting down; clients reconnect by themselves (to another server when there is one)");
      server_->SendToMany(ids, Serialize(m));
      for (SessionId id : ids) server_->Close(id, 1001, "server shutting down");  // after the error
    };
    steps.finish_recordings = [this] { recordings_->FinishAll(); };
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
    if (!OnlyReloadableChanged(applied_, fresh)) {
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

  int port() const override { return server_ ? server_->port() : 0; }
  bool tls() const override { return server_ && server_->tls(); }
  bool Failed() const override { return failed_.load(); }

  // ---------------------------------------------------------------- transport::Handler
  // The transport may call back before Init has stored server_ (it serves from inside Start);
  // that window is a few instructions long, so the service thread just waits it out.
  void AwaitStart() const {
    while (!ready_.load(std::memory_order_acquire)) std::this_thread::yield();
  }

  void OnOpen(SessionId id, const std::string& peer) override {
    AwaitStart();
    rooms_->Open(id, peer, NowUs());
    v1::ServerMessage m;
    auto* w = m.mutable_welcome();
    w->set_protocol_version(1);
    w->set_server_version("splatcast 0.1.0");
    w->set_session_id(id);
    w->set_server_time_us(NowUs());
    w->set_max_message_bytes(uint32_t(config_.max_message_bytes));
    Send(id, m);
  }

  void OnClose(SessionId id) override { rooms_->Close(id, NowUs()); }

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

  // Protocol dispatch: decode, charge the session's rate limits, hand plain values to the model.
  void OnMessage(SessionId id, std::span<const uint8_t> data, bool binary) override {
    AwaitStart();
    using rooms::Refusal;
    if (!binary) {
      return rooms_->Refuse(id, 0, Refusal::kBadMessage, "text frames are not accepted: send binary ClientMessage protobufs", "text");
    }
    v1::ClientMessage m;
    if (!m.ParseFromArray(data.data(), int(data.size()))) {
      return rooms_->Refuse(id, 0, Refusal::kBadMessage, "undecodable ClientMessage (" + std::to_string(data.size()) + " bytes)", "parse");
    }
    const uint32_t rid = m.request_id();
    const int64_t now = NowUs();
    if (!rooms_->Admit(id, KindOf(m), rid, now)) return;
    switch (m.body_case()) {
      case v1::ClientMessage::kJoinRoom: return rooms_->Join(id, FromProto(m.join_room()), rid, now);
      case v1::ClientMessage::kLeaveRoom: return rooms_->Leave(id, now);
      case v1::ClientMessage::kSubscribe: return rooms_->Subscribe(id, m.subscribe().stream_id(), rid);
      case v1::ClientMessage::kUnsubscribe: return rooms_->Unsubscribe(id, m.unsubscribe().stream_id());
      case v1::ClientMessage::kSetCamera: {
        const auto& c = m.set_camera();
        rooms::Camera cam = FromProto(c.camera());
        if (auto it = avatars_.find(c.avatar_id()); it != avatars_.end()) {
          // Zero means the default framing; stored and reported as the value it stands for.
          if (cam.distance == 0) cam.distance = DefaultDistance(it->second->config);
          if (cam.fov_deg == 0) cam.fov_deg = kDefaultFovDeg;
        }
        if (!rooms_->SetCamera(id, c.avatar_id(), cam, rid, now)) return;
        avatars_.at(c.avatar_id())->pipeline->SetView({cam.yaw_deg, cam.pitch_deg, cam.distance, cam.fov_deg});
        return;
      }
      case v1::ClientMessage::kSetBlendshapes: return HandleBlendshapes(id, rid, m.set_blendshapes(), now);
      case v1::ClientMessage::kRequestKeyframe: {
        uint32_t s = m.request_keyframe().stream_id();
        if (!rooms_->IsSubscribed(id, s)) {
          return rooms_->Refuse(id, rid, Refusal::kUnknownStream, "request_keyframe: not subscribed to stream " + std::to_string(s), "stream");
        }
        return OnKeyframeNeeded(s);
      }
      case v1::ClientMessage::kStartRecording: return HandleRecording(id, rid, m.start_recording().avatar_id(), true);
      case v1::ClientMessage::kStopRecording: return HandleRecording(id, rid, m.stop_recording().avatar_id(), false);
      case v1::ClientMessage::kStartReplay: return HandleReplay(id, rid, m.start_replay());
      case v1::ClientMessage::kStopReplay: {
        if (!rooms_->RequireControl(id, rid, "stop_replay")) return;
        if (auto a = rooms_->AvatarInRoom(id, m.stop_replay().avatar_id(), rid, "stop_replay")) recordings_->StopReplay(*a);
        return;
      }
      case v1::ClientMessage::kBindSource: return HandleBindSource(id, rid, m.bind_source());
      case v1::ClientMessage::kPing: {
        if (m.ping().last_rtt_us() > 0) rooms_->ReportRtt(id, m.ping().last_rtt_us());
        v1::ServerMessage r;
        r.set_request_id(rid);
        r.mutable_pong()->set_client_time_us(m.ping().client_time_us());
        r.mutable_pong()->set_server_time_us(NowUs());
        return Send(id, r);
      }
      case v1::ClientMessage::kAck: return rooms_->Ack(id, m.ack().frame_id());
      case v1::ClientMessage::kSendAudio: return ForwardAudio(id, rid, m.send_audio(), now);
      case v1::ClientMessage::kMuteParticipant: {
        rooms_->Mute(id, m.mute_participant().session_id(), m.mute_participant().muted(), rid, now);
        return;
      }
      case v1::ClientMessage::BODY_NOT_SET: break;
    }
    rooms_->Refuse(id, rid, Refusal::kBadMessage, "empty or unknown ClientMessage body", "empty");
  }

  // ---------------------------------------------------------------- pipeline::ChunkSink
  void OnChunk(const pipeline::EncodedChunk& c) override {
    auto it = streams_.find(c.stream_id);
    if (it == streams_.end()) return;
    const StreamState& s = it->second;
    s.avatar->render_time.Observe(c.render_us / 1e6);
    s.avatar->encode_time.Observe(c.encode_us / 1e6);
    std::vector<SessionId> subs = rooms_->Subscribers(c.stream_id);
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
    server_->SendToMany(subs, Serialize(m, c.stream_id, c.keyframe));  // one serialisation, every subscriber
  }

  // ---------------------------------------------------------------- rooms::RoomEvents
  void SendRoomState(std::span<const SessionId> to, const rooms::RoomSnapshot& state, uint32_t rid) override {
    if (!server_) return;
    v1::ServerMessage m;
    m.set_request_id(rid);
    *m.mutable_room_state() = ToProto(state, config_.width, config_.height, config_.fps);
    server_->SendToMany(to, Serialize(m));
    // A joiner learns the room's mocap inputs at once, not at the next periodic status.
    if (state.event == rooms::RoomEvent::kSnapshot) {
      v1::ServerMessage ms;
      *ms.mutable_mocap_status() = mocap_status_->Build(state, NowUs());
      server_->SendToMany(to, Serialize(ms));
    }
  }

  void SendError(SessionId to, uint32_t rid, rooms::Refusal code, const std::string& message) override {
    Send(to, ErrorMessage(rid, ToProto(code), message));
  }

  void CloseSession(SessionId id, uint16_t code, const std::string& reason) override {
    if (server_) server_->Close(id, code, reason);
  }

  void Subscribed(SessionId id, uint32_t stream_id, uint32_t rid, int viewers) override {
    const StreamState& st = streams_.at(stream_id);
    if (server_) server_->ResetStream(id, stream_id);  // the session starts at the next keyframe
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
    Send(id, m);  // queued before any chunk of the stream
    st.avatar->pipeline->SetViewers(stream_id, viewers);
    st.avatar->pipeline->RequestKeyframe(stream_id);
  }

  void Unsubscribed(SessionId id, uint32_t stream_id, int viewers) override {
    const StreamState& st = streams_.at(stream_id);
    if (st.avatar->pipeline) st.avatar->pipeline->SetViewers(stream_id, viewers);
    if (server_) server_->ResetStream(id, stream_id);
  }

  void ManualControlEnded(const std::string& avatar_id) override {
    auto& a = *avatars_.at(avatar_id);
    if (a.pipeline) a.pipeline->SetOverride(std::nullopt);
  }

 private:
  void Send(SessionId id, const v1::ServerMessage& m) {
    if (server_) server_->Send(id, Serialize(m));
  }

  // A selective forwarder: each packet is serialised once and queued for every other participant
  // in the transport's audio queue (never behind video); nothing is decoded or mixed here.
  void ForwardAudio(SessionId id, uint32_t rid, const v1::SendAudio& a, int64_t now) {
    auto to = rooms_->AudioTargets(id, a.avatar_id(), a.opus().size(), rid, now);
    if (!to || to->empty() || !server_) return;
    v1::ServerMessage m;
    auto* p = m.mutable_audio_packet();
    p->set_session_id(id);
    p->set_avatar_id(a.avatar_id());
    p->set_sequence(a.sequence());
    p->set_capture_time_us(a.capture_time_us());
    p->set_opus(a.opus());
    p->set_forward_time_us(NowUs());
    server_->SendToMany(*to, SerializeAudio(m));
  }

  void HandleBlendshapes(SessionId id, uint32_t rid, const v1::SetBlendshapes& b, int64_t now) {
    using rooms::Refusal;
    if (!rooms_->RequireControl(id, rid, "set_blendshapes")) return;
    auto aid = rooms_->AvatarInRoom(id, b.avatar_id(), rid, "set_blendshapes");
    if (!aid) return;
    AvatarState& a = *avatars_.at(*aid);
    if (!b.override()) {
      if (rooms_->ReleaseManual(id, *aid, rid, now)) a.pipeline->SetOverride(std::nullopt);
      return;
    }
    arkit::BlendshapeFrame f;
    {
      std::lock_guard lock(a.override_mutex);
      f = a.override_frame;
    }
    auto refuse = [&](const std::string& why) {
      rooms_->Refuse(id, rid, Refusal::kInvalidArgument, "set_blendshapes: " + why, "argument");
    };
    for (const auto& [name, value] : b.weights().weights()) {
      auto idx = arkit::IndexOf(name);
      if (!idx) return refuse("unknown blendshape '" + core::SafeText(name, 64) + "'");
      if (!std::isfinite(value)) return refuse("'" + core::SafeText(name, 64) + "' is not a finite number");
      f.weights[*idx] = std::clamp(value, 0.f, 1.f);
    }
    if (b.weights().head_rotation_size() > 0) {
      if (b.weights().head_rotation_size() != 3) return refuse("head_rotation needs 3 values");
      for (int i = 0; i < 3; ++i) {
        float v = b.weights().head_rotation(i);
        if (!std::isfinite(v) || std::fabs(v) > 3.2f) return refuse("head_rotation outside +-pi");
        f.head_rotation[size_t(i)] = v;
      }
      f.has_head_rotation = true;
    }
    if (!rooms_->TakeManual(id, *aid, rid, now)) return;
    {
      std::lock_guard lock(a.override_mutex);
      a.override_frame = f;
    }
    a.pipeline->SetOverride(f);
  }

  void HandleRecording(SessionId id, uint32_t rid, const std::string& avatar_id, bool start) {
    const char* action = start ? "start_recording" : "stop_recording";
    if (!rooms_->RequireControl(id, rid, action)) return;
    std::vector<std::string> targets;
    if (avatar_id.empty()) {
      targets = rooms_->AvatarsInRoom(id);
      if (targets.empty()) return rooms_->Refuse(id, rid, rooms::Refusal::kNotInRoom, std::string(action) + ": join a room first", "avatar");
    } else if (auto a = rooms_->AvatarInRoom(id, avatar_id, rid, action)) {
      targets.push_back(*a);
    } else {
      return;
    }
    for (const std::string& aid : targets) {
      v1::ServerMessage m;
      m.set_request_id(rid);
      auto* rs = m.mutable_recording_status();
      rs->set_avatar_id(aid);
      if (start) {
        auto path = recordings_->StartRecording(aid);
        if (!path) {
          Send(id, ErrorMessage(rid, v1::Error::CODE_UNAVAILABLE, "start_recording: " + path.error().ToString()));
          continue;
        }
        rs->set_active(true);
        rs->set_path(*path);
      } else {
        auto stopped = recordings_->StopRecording(aid);
        rs->set_frames_written(stopped.frames);
        rs->set_path(stopped.path);
      }
      Send(id, m);
      UpdateAvatarStatus(aid);
    }
  }

  void HandleReplay(SessionId id, uint32_t rid, const v1::StartReplay& r) {
    if (!rooms_->RequireControl(id, rid, "start_replay")) return;
    auto aid = rooms_->AvatarInRoom(id, r.avatar_id(), rid, "start_replay");
    if (!aid) return;
    // Parsed on the loader thread: a 100 MB file must not stall this one (health, pings, video).
    Status st = recordings_->StartReplay(*aid, r.recording(), r.loop(), [this, id, rid](Status outcome) {
      if (!outcome) Send(id, ErrorMessage(rid, v1::Error::CODE_INVALID_ARGUMENT, "start_replay: " + outcome.error().message));
    });
    if (st) return;
    if (st.error().code == ErrorCode::kInvalidArgument) {
      return rooms_->Refuse(id, rid, rooms::Refusal::kInvalidArgument, "start_replay: " + st.error().message, "argument");
    }
    Send(id, ErrorMessage(rid, st.error().code == ErrorCode::kNotFound ? v1::Error::CODE_INVALID_ARGUMENT : v1::Error::CODE_UNAVAILABLE,
                          "start_replay: " + st.error().message));
  }

  void HandleBindSource(SessionId id, uint32_t rid, const v1::BindSource& b) {
    if (!rooms_->RequireControl(id, rid, "bind_source")) return;
    if (!ingest_) return Send(id, ErrorMessage(rid, v1::Error::CODE_UNAVAILABLE, "bind_source: no mocap listeners configured"));
    if (!b.avatar_id().empty() && !avatars_.count(b.avatar_id())) {
      return rooms_->Refuse(id, rid, rooms::Refusal::kUnknownAvatar, "bind_source: no avatar '" + core::SafeText(b.avatar_id(), 64) + "'", "avatar");
    }
    Status st = b.sender().empty() ? ingest_->BindAvatar(b.listener(), b.avatar_id())
                                   : ingest_->BindSender(b.listener(), b.sender(), b.avatar_id());
    if (!st) return rooms_->Refuse(id, rid, rooms::Refusal::kInvalidArgument, "bind_source: " + core::SafeText(st.error().message, 200), "argument");
    SPLATCAST_LOG_INFO("server", "listener '{}'{} now drives {}", b.listener(), b.sender().empty() ? "" : " sender " + b.sender(),
                       b.avatar_id().empty() ? "nothing" : "'" + b.avatar_id() + "'");
    v1::ServerMessage m;
    m.set_request_id(rid);
    auto* r = m.mutable_source_bound();
    r->set_listener(b.listener());
    r->set_sender(b.sender());
    r->set_avatar_id(b.avatar_id());
    Send(id, m);
  }

  void UpdateAvatarStatus(const std::string& avatar_id) {
    AvatarState& a = *avatars_.at(avatar_id);
    rooms_->SetAvatarStatus(avatar_id, a.pipeline && a.pipeline->MocapLive(), recordings_->IsRecording(avatar_id), NowUs());
  }

  // ---------------------------------------------------------------- housekeeping, stats
  // Every 20 ms: the room model's deadlines and coalesced snapshots; every 100 ms: recordings
  // and avatar liveness; then the periodic client stats and log line.
  void Housekeeping() {
    int64_t last_slow = 0, last_stats = NowUs(), last_client_stats = NowUs(), last_mocap_status = 0;
    while (!stop_.load()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      int64_t now = NowUs();
      rooms_->Tick(now);
      if (now - last_slow < 100'000) continue;
      last_slow = now;
      recordings_->Housekeeping(now);
      for (auto& [id, a] : avatars_) UpdateAvatarStatus(id);
      if (now - last_mocap_status >= kMocapStatusIntervalUs) {
        last_mocap_status = now;
        SendMocapStatus(now);
      }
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

  // ---------------------------------------------------------------- mocap status
  // Every second one MocapStatus per room with joined sessions (never per packet).
  static constexpr int64_t kMocapStatusIntervalUs = 1'000'000;

  void SendMocapStatus(int64_t now) {
    if (ingest_) mocap_status_->Refresh(ingest_->Stats(), now);
    std::map<std::string, std::vector<SessionId>> by_room;
    for (const auto& s : rooms_->JoinedSessions()) by_room[s.room].push_back(s.id);
    for (const auto& [room, ids] : by_room) {
      v1::ServerMessage m;
      *m.mutable_mocap_status() = mocap_status_->Build(rooms_->Snapshot(room), now);
      server_->SendToMany(ids, Serialize(m));
    }
  }

  void SendClientStats() {
    std::map<std::string, float> room_fps;
    for (auto& [aid, a] : avatars_) room_fps[a->room] += float(FpsOf(*a));
    for (const auto& s : rooms_->JoinedSessions()) {
      auto st = server_->Stats(s.id);
      if (!st) continue;
      v1::ServerMessage m;
      auto* x = m.mutable_stats();
      x->set_frames_sent(st->video_frames_sent);
      x->set_frames_dropped(st->video_frames_dropped);
      x->set_bytes_sent(st->bytes_sent);
      x->set_queue_bytes(uint32_t(st->queue_bytes));
      x->set_last_acked_frame_id(s.last_ack);
      x->set_rtt_us(s.rtt_us);
      x->set_server_fps(room_fps[s.room]);
      Send(s.id, m);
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

 public:
  void LogStats() override {
    std::string line;
    size_t viewers = 0;
    for (const auto& [room, n] : rooms_->ViewersPerRoom()) viewers += n;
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

 private:
  std::string Metrics() {
    MetricsSnapshot m;
    m.up = !failed_.load();
    m.transport = server_->Counters();
    m.rooms = rooms_->Counters();
    m.viewers_per_room = rooms_->ViewersPerRoom();
    for (auto& [id, a] : avatars_) {
      m.avatars.push_back({id, a->pipeline->Stats(), &a->latency, &a->render_time, &a->encode_time,
                           recordings_->FramesWritten(id)});
    }
    if (ingest_) m.ingest = ingest_->Stats();
    return WriteMetrics(m);
  }

  ServerConfig config_;
  DaemonOptions options_;
  std::unique_ptr<ingest::Ingest> ingest_;
  std::unique_ptr<Recordings> recordings_;
  std::map<std::string, std::unique_ptr<AvatarState>> avatars_;  // immutable after Init
  std::map<uint32_t, StreamState> streams_;                       // immutable after Init
  std::unique_ptr<rooms::RoomModel> rooms_;
  std::unique_ptr<transport::WebSocketServer> server_;

  std::unique_ptr<MocapStatusBuilder> mocap_status_;

  std::mutex fps_mutex_;
  std::map<std::string, std::tuple<int64_t, uint64_t, double>> fps_;

  ServerConfig applied_;  // the configuration last applied (main thread: Init, Reload)
  lifecycle::Drainer drainer_;

  std::atomic<bool> ready_{false};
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
