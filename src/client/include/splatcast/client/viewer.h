// The headless viewer: joins a room over the splatcast.v1 protocol, subscribes, decodes the
// video with libavcodec and records per-frame timing. Used by `splatcast client`, the
// integration tests and bench/e2e.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <splatcast/client/websocket_client.h>
#include <splatcast/core/image.h>
#include <splatcast/core/result.h>
#include <splatcast/encode/decoder.h>

#include "splatcast/v1/client.pb.h"
#include "splatcast/v1/server.pb.h"

namespace splatcast::client {

struct ViewerOptions {
  std::string host = "127.0.0.1";
  int port = 8080;
  std::string path = "/";      // upgrade path; "/?room=R" as the web client sends it
  std::string name = "headless";
  std::string admin_token;     // JoinRoom.admin_token (control actions, when the server has one)
  bool decode = true;          // false: count frames only (cheap, for 100-viewer runs)
  int recv_buffer_bytes = 0;   // > 0: shrink SO_RCVBUF
  int64_t read_bytes_per_s = 0;  // > 0: read no faster (a viewer behind a slow link)
  bool keep_audio = false;       // collect AudioPackets for TakeAudio() (else they are dropped)
  int timeout_ms = 3000;
};

struct FrameEvent {
  uint32_t stream_id = 0;
  uint32_t frame_id = 0;
  bool keyframe = false;
  bool decoded = false;         // a picture came out (only when decoding)
  int64_t receive_us = 0;       // steady clock when the chunk was fully received
  int64_t decoded_us = 0;       // steady clock after decoding (== receive_us without decoding)
  int64_t mocap_receive_time_us = 0;
  uint64_t mocap_sequence = 0;
  int64_t render_start_us = 0;  // server's steady clock (the same as ours on one machine)
  uint32_t render_us = 0;
  uint32_t encode_us = 0;
  int64_t send_time_us = 0;
  size_t bytes = 0;
};

struct StreamCounters {
  uint64_t frames = 0;
  uint64_t gaps = 0;           // frame ids skipped between received frames
  uint32_t first_id = 0;
  uint32_t last_id = 0;
  uint64_t decode_errors = 0;
};

class Viewer {
 public:
  static Result<std::unique_ptr<Viewer>> Connect(const ViewerOptions& options);

  // Joins and waits for the snapshot (or the error the server sends back).
  Result<v1::RoomState> Join(const std::string& room, const std::string& token,
                             v1::Codec auto_subscribe = v1::CODEC_H264);
  Status Send(const v1::ClientMessage& message);
  Status Subscribe(uint32_t stream_id);

  // Reads server messages until a video chunk arrives (returned) or timeout (nullopt).
  // Other messages update room_state(), errors(), stream configs. Connection loss is an error.
  Result<std::optional<FrameEvent>> Next(int timeout_ms);
  // Waits for the next message of the given body case, handling everything else.
  Result<v1::ServerMessage> WaitFor(v1::ServerMessage::BodyCase body, int timeout_ms);

  const core::Image& last_image(uint32_t stream_id) const;  // empty until decoded
  const v1::RoomState& room_state() const { return room_; }
  const std::vector<v1::Error>& errors() const { return errors_; }
  // The voice packets received since the last call (with ViewerOptions::keep_audio).
  std::vector<v1::AudioPacket> TakeAudio() { return std::exchange(audio_, {}); }
  const std::map<uint32_t, v1::StreamConfig>& stream_configs() const { return configs_; }
  const std::map<uint32_t, StreamCounters>& counters() const { return counters_; }
  const v1::Welcome& welcome() const { return welcome_; }
  WebSocketClient& socket() { return *ws_; }

 private:
  Status Handle(const v1::ServerMessage& m, int64_t now_us, std::optional<FrameEvent>* frame);

  ViewerOptions options_;
  std::unique_ptr<WebSocketClient> ws_;
  v1::Welcome welcome_;
  v1::RoomState room_;
  std::vector<v1::Error> errors_;
  std::vector<v1::AudioPacket> audio_;
  std::map<uint32_t, v1::StreamConfig> configs_;
  std::map<uint32_t, StreamCounters> counters_;
  std::map<uint32_t, std::unique_ptr<encode::VideoDecoder>> decoders_;
  std::map<uint32_t, core::Image> images_;
};

// Steady-clock microseconds: the same clock the server stamps VideoChunk times with.
int64_t SteadyNowUs();

}  // namespace splatcast::client
