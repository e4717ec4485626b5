// splatcast.v1 messages <-> the session layer's plain structs, and one serialisation per
// outbound message. The only place in the daemon that knows both the protobufs and rooms::.
#pragma once

#include <splatcast/rooms/room_model.h>
#include <splatcast/transport/websocket_server.h>

#include "splatcast/v1/client.pb.h"
#include "splatcast/v1/server.pb.h"

namespace splatcast::server {

// The rate-limit class a client message is charged to.
rooms::MessageKind KindOf(const v1::ClientMessage& m);

rooms::JoinRequest FromProto(const v1::JoinRoom& j);
rooms::Camera FromProto(const v1::OrbitCamera& c);

v1::Error::Code ToProto(rooms::Refusal code);
v1::Codec ToProto(rooms::Codec codec);
// `width`.. `fps` describe every stream (one render size per server).
v1::RoomState ToProto(const rooms::RoomSnapshot& s, int width, int height, int fps);

// Serialised once, shared by every recipient.
transport::OutMessagePtr Serialize(const v1::ServerMessage& m, uint32_t stream_id = 0,
                                   bool keyframe = false);
// A voice packet: the transport's audio queue (oldest dropped, sent before video).
transport::OutMessagePtr SerializeAudio(const v1::ServerMessage& m);
v1::ServerMessage ErrorMessage(uint32_t request_id, v1::Error::Code code,
                               const std::string& message);

}  // namespace splatcast::server
