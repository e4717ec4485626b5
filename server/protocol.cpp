#include "protocol.h"

namespace splatcast::server {

rooms::MessageKind KindOf(const v1::ClientMessage& m) {
  using K = rooms::MessageKind;
  switch (m.body_case()) {
    case v1::ClientMessage::kSetBlendshapes:
      return K::kManual;
    case v1::ClientMessage::kRequestKeyframe:
      return K::kKeyframe;
    case v1::ClientMessage::kPing:
      return K::kPing;
    case v1::ClientMessage::kSendAudio:
      return K::kAudio;
    case v1::ClientMessage::kAck:
    case v1::ClientMessage::BODY_NOT_SET:
      return K::kOther;
    default:
      return K::kState;  // join, leave, subscribe, camera, recording, replay, binding
  }
}

rooms::JoinRequest FromProto(const v1::JoinRoom& j) {
  rooms::JoinRequest r;
  r.room = j.room();
  r.token = j.token();
  r.admin_token = j.admin_token();
  r.name = j.name();
  if (j.auto_subscribe() == v1::CODEC_H264) r.auto_subscribe = rooms::Codec::kH264;
  if (j.auto_subscribe() == v1::CODEC_JPEG) r.auto_subscribe = rooms::Codec::kJpeg;
  return r;
}

rooms::Camera FromProto(const v1::OrbitCamera& c) {
  return {c.yaw_deg(), c.pitch_deg(), c.distance(), c.fov_deg()};
}

v1::Error::Code ToProto(rooms::Refusal code) {
  using R = rooms::Refusal;
  switch (code) {
    case R::kBadMessage:
      return v1::Error::CODE_BAD_MESSAGE;
    case R::kUnknownRoom:
      return v1::Error::CODE_UNKNOWN_ROOM;
    case R::kPermissionDenied:
      return v1::Error::CODE_PERMISSION_DENIED;
    case R::kNotInRoom:
      return v1::Error::CODE_NOT_IN_ROOM;
    case R::kUnknownStream:
      return v1::Error::CODE_UNKNOWN_STREAM;
    case R::kUnknownAvatar:
      return v1::Error::CODE_UNKNOWN_AVATAR;
    case R::kInvalidArgument:
      return v1::Error::CODE_INVALID_ARGUMENT;
    case R::kUnavailable:
      return v1::Error::CODE_UNAVAILABLE;
    case R::kRateLimited:
      return v1::Error::CODE_RATE_LIMITED;
  }
  return v1::Error::CODE_UNSPECIFIED;
}

v1::Codec ToProto(rooms::Codec codec) {
  return codec == rooms::Codec::kJpeg ? v1::CODEC_JPEG : v1::CODEC_H264;
}

namespace {

v1::RoomState::Event ToProto(rooms::RoomEvent e) {
  using E = rooms::RoomEvent;
  switch (e) {
    case E::kSnapshot:
      return v1::RoomState::EVENT_SNAPSHOT;
    case E::kViewerJoined:
      return v1::RoomState::EVENT_VIEWER_JOINED;
    case E::kViewerLeft:
      return v1::RoomState::EVENT_VIEWER_LEFT;
    case E::kAvatarChanged:
      return v1::RoomState::EVENT_AVATAR_CHANGED;
    case E::kChanged:
      return v1::RoomState::EVENT_CHANGED;
  }
  return v1::RoomState::EVENT_UNSPECIFIED;
}

void Fill(const rooms::ViewerRef& v, v1::ViewerInfo* out) {
  out->set_session_id(v.id);
  out->set_name(v.name);
  out->set_muted(v.muted);
}

}  // namespace

v1::RoomState ToProto(const rooms::RoomSnapshot& s, int width, int height, int fps) {
  v1::RoomState rs;
  rs.set_room(s.room);
  rs.set_event(ToProto(s.event));
  if (s.viewer.id) Fill(s.viewer, rs.mutable_viewer());
  for (const auto& a : s.avatars) {
    auto* ai = rs.add_avatars();
    ai->set_avatar_id(a.id);
    ai->set_display_name(a.name);
    ai->set_mocap_live(a.mocap_live);
    ai->set_recording(a.recording);
    auto* cam = ai->mutable_camera();
    cam->set_yaw_deg(a.camera.yaw_deg);
    cam->set_pitch_deg(a.camera.pitch_deg);
    cam->set_distance(a.camera.distance);
    cam->set_fov_deg(a.camera.fov_deg);
    ai->set_manual_override(a.manual_holder.id != 0);
    if (a.manual_holder.id) Fill(a.manual_holder, ai->mutable_manual_holder());
    for (const auto& st : a.streams) {
      auto* si = ai->add_streams();
      si->set_stream_id(st.id);
      si->set_codec(ToProto(st.codec));
      si->set_width(uint32_t(width));
      si->set_height(uint32_t(height));
      si->set_fps(uint32_t(fps));
    }
  }
  for (const auto& v : s.viewers) Fill(v, rs.add_viewers());
  return rs;
}

namespace {

std::shared_ptr<transport::OutMessage> Bytes(const v1::ServerMessage& m) {
  auto out = std::make_shared<transport::OutMessage>();
  out->bytes.resize(m.ByteSizeLong());
  m.SerializeToArray(out->bytes.data(), int(out->bytes.size()));
  return out;
}

}  // namespace

transport::OutMessagePtr Serialize(const v1::ServerMessage& m, uint32_t stream_id, bool keyframe) {
  auto out = Bytes(m);
  out->stream_id = stream_id;
  out->keyframe = keyframe;
  return out;
}

transport::OutMessagePtr SerializeAudio(const v1::ServerMessage& m) {
  auto out = Bytes(m);
  out->audio = true;
  return out;
}

v1::ServerMessage ErrorMessage(uint32_t request_id, v1::Error::Code code,
                               const std::string& message) {
  v1::ServerMessage m;
  m.set_request_id(request_id);
  m.mutable_error()->set_code(code);
  m.mutable_error()->set_message(message);
  return m;
}

}  // namespace splatcast::server
