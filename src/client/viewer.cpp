#include <splatcast/client/viewer.h>

#include <chrono>

namespace splatcast::client {

int64_t SteadyNowUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

Result<std::unique_ptr<Viewer>> Viewer::Connect(const ViewerOptions& options) {
  auto ws = WebSocketClient::Connect(options.host, options.port, options.path, "splatcast.v1", options.timeout_ms,
                                     options.recv_buffer_bytes);
  if (!ws) return Unexpected(ws.error());
  std::unique_ptr<Viewer> v(new Viewer());
  v->options_ = options;
  v->ws_ = std::move(*ws);
  v->ws_->SetReadRate(options.read_bytes_per_s);
  auto welcome = v->WaitFor(v1::ServerMessage::kWelcome, options.timeout_ms);
  if (!welcome) return Unexpected(welcome.error().WithContext("waiting for Welcome"));
  v->welcome_ = welcome->welcome();
  return v;
}

Status Viewer::Send(const v1::ClientMessage& message) {
  std::string bytes = message.SerializeAsString();
  return ws_->SendBinary(std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()));
}

Result<v1::RoomState> Viewer::Join(const std::string& room, const std::string& token, v1::Codec auto_subscribe) {
  v1::ClientMessage m;
  m.set_request_id(1);
  auto* j = m.mutable_join_room();
  j->set_room(room);
  j->set_token(token);
  j->set_name(options_.name);
  j->set_auto_subscribe(auto_subscribe);
  j->set_admin_token(options_.admin_token);
  size_t errors_before = errors_.size();
  SPLATCAST_RETURN_IF_ERROR(Send(m));
  int64_t deadline = SteadyNowUs() + int64_t(options_.timeout_ms) * 1000;
  while (SteadyNowUs() < deadline) {
    auto r = WaitFor(v1::ServerMessage::kRoomState, int((deadline - SteadyNowUs()) / 1000));
    if (errors_.size() > errors_before) {
      return Unexpected(ErrorCode::kPermissionDenied, "join '" + room + "': " + errors_.back().message());
    }
    if (!r) return Unexpected(r.error());
    if (r->room_state().event() == v1::RoomState::EVENT_SNAPSHOT) return r->room_state();
  }
  return Unexpected(ErrorCode::kNotFound, "join '" + room + "': timeout");
}

Status Viewer::Subscribe(uint32_t stream_id) {
  v1::ClientMessage m;
  m.mutable_subscribe()->set_stream_id(stream_id);
  return Send(m);
}

Result<v1::ServerMessage> Viewer::WaitFor(v1::ServerMessage::BodyCase body, int timeout_ms) {
  int64_t deadline = SteadyNowUs() + int64_t(timeout_ms) * 1000;
  while (true) {
    int left = int((deadline - SteadyNowUs()) / 1000);
    if (left < 0) return Unexpected(ErrorCode::kNotFound, "timeout");
    auto msg = ws_->Receive(left);
    if (!msg) return Unexpected(msg.error());
    v1::ServerMessage m;
    if (!m.ParseFromArray(msg->data.data(), int(msg->data.size()))) {
      return Unexpected(ErrorCode::kParse, "viewer: undecodable ServerMessage");
    }
    std::optional<FrameEvent> frame;
    SPLATCAST_RETURN_IF_ERROR(Handle(m, SteadyNowUs(), &frame));
    if (m.body_case() == body) return m;
    if (body == v1::ServerMessage::kRoomState && m.body_case() == v1::ServerMessage::kError) return m;
  }
}

Result<std::optional<FrameEvent>> Viewer::Next(int timeout_ms) {
  int64_t deadline = SteadyNowUs() + int64_t(timeout_ms) * 1000;
  while (true) {
    int left = int((deadline - SteadyNowUs()) / 1000);
    if (left < 0) return std::optional<FrameEvent>();
    auto msg = ws_->Receive(left);
    if (!msg) {
      if (msg.error().message == "timeout") return std::optional<FrameEvent>();
      return Unexpected(msg.error());
    }
    int64_t now = SteadyNowUs();
    v1::ServerMessage m;
    if (!m.ParseFromArray(msg->data.data(), int(msg->data.size()))) {
      return Unexpected(ErrorCode::kParse, "viewer: undecodable ServerMessage");
    }
    std::optional<FrameEvent> frame;
    SPLATCAST_RETURN_IF_ERROR(Handle(m, now, &frame));
    if (frame) return frame;
  }
}

Status Viewer::Handle(const v1::ServerMessage& m, int64_t now_us, std::optional<FrameEvent>* frame) {
  switch (m.body_case()) {
    case v1::ServerMessage::kWelcome: welcome_ = m.welcome(); break;
    case v1::ServerMessage::kRoomState: room_ = m.room_state(); break;
    case v1::ServerMessage::kError: errors_.push_back(m.error()); break;
    case v1::ServerMessage::kAudioPacket:
      if (options_.keep_audio) audio_.push_back(m.audio_packet());
      break;
    case v1::ServerMessage::kStreamConfig: {
      const auto& c = m.stream_config();
      configs_[c.stream_id()] = c;
      if (options_.decode) {
        auto dec = encode::CreateVideoDecoder(c.codec() == v1::CODEC_JPEG ? encode::Codec::kJpeg
                                                                           : encode::Codec::kH264);
        if (!dec) return Unexpected(dec.error());
        decoders_[c.stream_id()] = std::move(*dec);
      }
      break;
    }
    case v1::ServerMessage::kVideoChunk: {
      const auto& c = m.video_chunk();
      FrameEvent e;
      e.stream_id = c.stream_id();
      e.frame_id = c.frame_id();
      e.keyframe = c.keyframe();
      e.receive_us = now_us;
      e.decoded_us = now_us;
      e.mocap_receive_time_us = c.mocap_receive_time_us();
      e.mocap_sequence = c.mocap_sequence();
      e.render_start_us = c.render_start_us();
      e.render_us = c.render_us();
      e.encode_us = c.encode_us();
      e.send_time_us = c.send_time_us();
      e.bytes = c.data().size();
      StreamCounters& sc = counters_[c.stream_id()];
      if (sc.frames == 0) {
        sc.first_id = c.frame_id();
      } else if (c.frame_id() > sc.last_id + 1) {
        sc.gaps += c.frame_id() - sc.last_id - 1;
      }
      sc.last_id = c.frame_id();
      ++sc.frames;
      if (options_.decode) {
        auto it = decoders_.find(c.stream_id());
        if (it != decoders_.end()) {
          auto got = it->second->Decode(
              std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(c.data().data()), c.data().size()),
              &images_[c.stream_id()]);
          if (!got) {
            ++sc.decode_errors;
          } else {
            e.decoded = *got;
          }
          e.decoded_us = SteadyNowUs();
        }
      }
      *frame = e;
      break;
    }
    default:
      break;
  }
  return Ok();
}

const core::Image& Viewer::last_image(uint32_t stream_id) const {
  static const core::Image kEmpty;
  auto it = images_.find(stream_id);
  return it == images_.end() ? kEmpty : it->second;
}

}  // namespace splatcast::client
