// `splatcast client ws://host:port --room R`: the headless viewer. Joins a room, subscribes to
// every avatar's H.264 stream, decodes with libavcodec and reports frame rate, gaps and
// latency (mocap arrival at the server -> decoded here; same host only, steady clock).
// `--audio-out FILE.ogg` also keeps what the room's speakers said, one Ogg/Opus stream each.
#include <algorithm>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <splatcast/client/viewer.h>
#include <splatcast/image/png.h>
#include <splatcast/video/opus_file.h>

#include "command.h"

namespace splatcast::cli {
namespace {

struct ClientArgs {
  std::string url = "ws://127.0.0.1:8080";
  std::string room = "demo";
  std::string token;
  double seconds = 5;
  int frames = 0;
  bool jpeg = false;
  bool no_decode = false;
  std::string save_png;
  std::string audio_out;
};

// The voice packets by speaker, named as the room knows them.
std::vector<video::OpusTrack> Tracks(const std::vector<v1::AudioPacket>& packets,
                                     const v1::RoomState& room) {
  std::map<uint64_t, video::OpusTrack> by_speaker;
  for (const auto& p : packets) {
    auto& t = by_speaker[p.session_id()];
    t.packets.push_back({p.capture_time_us(), std::vector<uint8_t>(p.opus().begin(), p.opus().end())});
  }
  std::vector<video::OpusTrack> out;
  for (auto& [id, t] : by_speaker) {
    t.name = "session " + std::to_string(id);
    for (const auto& v : room.viewers()) {
      if (v.session_id() == id) t.name = v.name();
    }
    out.push_back(std::move(t));
  }
  return out;
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  size_t i = std::min(v.size() - 1, size_t(p * double(v.size() - 1) + 0.5));
  return v[i];
}

int RunClient(const ClientArgs& a) {
  std::string rest = a.url;
  if (rest.rfind("ws://", 0) == 0) rest = rest.substr(5);
  else if (rest.rfind("wss://", 0) == 0) return Fail("wss:// is not supported by the headless client");
  rest = rest.substr(0, rest.find('/'));
  auto colon = rest.rfind(':');
  client::ViewerOptions vo;
  vo.host = colon == std::string::npos ? rest : rest.substr(0, colon);
  vo.port = colon == std::string::npos ? 80 : std::atoi(rest.c_str() + colon + 1);
  vo.decode = !a.no_decode;
  vo.name = "splatcast-client";
  vo.keep_audio = !a.audio_out.empty();
  auto viewer = client::Viewer::Connect(vo);
  if (!viewer) return Fail(viewer.error().ToString());
  auto room = (*viewer)->Join(a.room, a.token, a.jpeg ? v1::CODEC_JPEG : v1::CODEC_H264);
  if (!room) return Fail(room.error().ToString());
  std::printf("joined room '%s': %d avatar(s), %d viewer(s)\n", room->room().c_str(), room->avatars_size(), room->viewers_size());
  int64_t start = client::SteadyNowUs(), end = start + int64_t(a.seconds * 1e6);
  std::vector<v1::AudioPacket> audio;
  std::vector<double> latency_ms, decode_ms;
  uint64_t last_seq = 0, frames = 0, decoded = 0;
  uint32_t last_stream = 0;
  while (client::SteadyNowUs() < end && (a.frames == 0 || int(frames) < a.frames)) {
    auto f = (*viewer)->Next(int((end - client::SteadyNowUs()) / 1000) + 1);
    if (!f) return Fail(f.error().ToString());
    if (!a.audio_out.empty()) {
      auto got = (*viewer)->TakeAudio();
      audio.insert(audio.end(), got.begin(), got.end());
    }
    if (!*f) continue;
    ++frames;
    last_stream = (*f)->stream_id;
    if ((*f)->decoded) ++decoded;
    decode_ms.push_back(((*f)->decoded_us - (*f)->receive_us) / 1000.0);
    if ((*f)->mocap_receive_time_us > 0 && (*f)->mocap_sequence != last_seq && (*f)->decoded) {
      latency_ms.push_back(((*f)->decoded_us - (*f)->mocap_receive_time_us) / 1000.0);
    }
    last_seq = (*f)->mocap_sequence;
  }
  double secs = (client::SteadyNowUs() - start) / 1e6;
  uint64_t gaps = 0;
  for (const auto& [id, c] : (*viewer)->counters()) gaps += c.gaps;
  for (const auto& [id, c] : (*viewer)->stream_configs()) {
    std::printf("stream %u: avatar '%s' %s %ux%u@%u\n", id, c.avatar_id().c_str(), c.codec_string().c_str(), c.width(), c.height(), c.fps());
  }
  std::printf("frames %llu (%.1f fps), decoded %llu, gaps %llu, decode p50 %.2f ms\n", (unsigned long long)frames,
              frames / secs, (unsigned long long)decoded, (unsigned long long)gaps, Percentile(decode_ms, 0.5));
  if (!latency_ms.empty()) {
    std::printf("latency mocap->decoded: p50 %.1f ms, p99 %.1f ms (%zu samples)\n", Percentile(latency_ms, 0.5),
                Percentile(latency_ms, 0.99), latency_ms.size());
  } else {
    std::printf("latency: no mocap-driven frames (send mocap to measure it)\n");
  }
  for (const auto& e : (*viewer)->errors()) std::printf("server error: %s\n", e.message().c_str());
  if (!a.save_png.empty()) {
    const auto& img = (*viewer)->last_image(last_stream);
    if (img.Empty()) return Fail("no decoded frame to save");
    if (auto st = image::WritePng(a.save_png, img); !st) return Fail(st.error().ToString());
    std::printf("saved %s\n", a.save_png.c_str());
  }
  if (!a.audio_out.empty()) {
    auto got = (*viewer)->TakeAudio();
    audio.insert(audio.end(), got.begin(), got.end());
    auto tracks = Tracks(audio, (*viewer)->room_state());
    if (auto st = video::WriteOggOpus(a.audio_out, tracks); !st) return Fail(st.error().ToString());
    std::printf("saved %s: %zu voice packet(s) from %zu speaker(s)\n", a.audio_out.c_str(), audio.size(),
                tracks.size());
  }
  return frames > 0 || !audio.empty() ? 0 : 1;
}

void RegisterClient(CLI::App& app) {
  auto* sub = app.add_subcommand("client", "Headless viewer: join a room, decode the H.264 stream, report fps and latency");
  static ClientArgs args;
  sub->add_option("url", args.url, "ws://host:port")->capture_default_str();
  sub->add_option("--room", args.room, "room to join")->capture_default_str();
  sub->add_option("--token", args.token, "room token");
  sub->add_option("--seconds", args.seconds, "how long to watch")->capture_default_str();
  sub->add_option("--frames", args.frames, "stop after this many frames (0 = no limit)");
  sub->add_flag("--jpeg", args.jpeg, "subscribe to the JPEG streams instead of H.264");
  sub->add_flag("--no-decode", args.no_decode, "count frames without decoding");
  sub->add_option("--save-png", args.save_png, "write the last decoded frame here");
  sub->add_option("--audio-out", args.audio_out, "save what the room's speakers said here (Ogg/Opus, one stream each)");
  SetAction(sub, [] { return RunClient(args); });
}

const CommandRegistrar kRegistrar("client", &RegisterClient);

}  // namespace
}  // namespace splatcast::cli
