// Voice through a real splatcastd: one participant sends Opus packets (made here with libopus),
// another receives them in order, on time and intact (decoded back to the tone that was sent),
// while a third one stalls; sessions that are not joined or are muted are refused.
#include <gtest/gtest.h>
#include <opus/opus.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <thread>

#include <splatcast/client/viewer.h>
#include <splatcast/client/websocket_client.h>
#include <splatcast/test/support.h>

#include "server_process.h"

namespace splatcast::test {
namespace {

namespace fs = std::filesystem;
using client::Viewer;
using client::ViewerOptions;

constexpr int kRate = 48000;
constexpr int kFrame = 960;  // 20 ms
constexpr double kToneHz = 440;
constexpr char kAdmin[] = "voice-admin-token-0123456789";

std::unique_ptr<Viewer> Join(int port, const std::string& name, const std::string& admin = "",
                             v1::Codec video = v1::CODEC_UNSPECIFIED) {
  ViewerOptions o;
  o.port = port;
  o.name = name;
  o.admin_token = admin;
  o.decode = false;
  auto v = Viewer::Connect(o);
  if (!v || !(*v)->Join("meeting", "", video)) return nullptr;
  return std::move(*v);
}

// `n` Opus packets of a 440 Hz tone.
std::vector<std::vector<uint8_t>> TonePackets(int n) {
  int err = 0;
  OpusEncoder* enc = opus_encoder_create(kRate, 1, OPUS_APPLICATION_VOIP, &err);
  EXPECT_EQ(err, OPUS_OK);
  opus_encoder_ctl(enc, OPUS_SET_BITRATE(24000));
  std::vector<std::vector<uint8_t>> out;
  std::vector<float> pcm(kFrame);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < kFrame; ++k) {
      double t = double(i * kFrame + k) / kRate;
      pcm[size_t(k)] = float(0.5 * std::sin(2 * std::numbers::pi * kToneHz * t));
    }
    std::vector<uint8_t> packet(1275);
    int bytes = opus_encode_float(enc, pcm.data(), kFrame, packet.data(), int(packet.size()));
    EXPECT_GT(bytes, 0);
    packet.resize(size_t(std::max(bytes, 0)));
    out.push_back(std::move(packet));
  }
  opus_encoder_destroy(enc);
  return out;
}

// Power at `hz` relative to the total (Goertzel), over the decoded packets.
double ToneShare(const std::vector<std::string>& packets, double hz) {
  int err = 0;
  OpusDecoder* dec = opus_decoder_create(kRate, 1, &err);
  EXPECT_EQ(err, OPUS_OK);
  std::vector<float> all;
  std::vector<float> pcm(kFrame);
  for (const auto& p : packets) {
    int n = opus_decode_float(dec, reinterpret_cast<const unsigned char*>(p.data()), int(p.size()),
                              pcm.data(), kFrame, 0);
    EXPECT_EQ(n, kFrame);
    all.insert(all.end(), pcm.begin(), pcm.begin() + std::max(n, 0));
  }
  opus_decoder_destroy(dec);
  const double w = 2 * std::numbers::pi * hz / kRate;
  double s1 = 0, s2 = 0, energy = 0;
  for (float x : all) {
    double s0 = x + 2 * std::cos(w) * s1 - s2;
    s2 = s1;
    s1 = s0;
    energy += double(x) * x;
  }
  double power = s1 * s1 + s2 * s2 - 2 * std::cos(w) * s1 * s2;  // |X(hz)|^2
  return energy > 0 ? 2 * power / (double(all.size()) * energy) : 0;
}

v1::ClientMessage Audio(uint32_t seq, const std::vector<uint8_t>& opus) {
  v1::ClientMessage m;
  auto* a = m.mutable_send_audio();
  a->set_sequence(seq);
  a->set_capture_time_us(client::SteadyNowUs());
  a->set_opus(opus.data(), opus.size());
  a->set_avatar_id("speaker");
  return m;
}

TEST(ServerVoice, PacketsReachTheOthersInOrderOnTimeAndIntactWhileOneListenerStalls) {
  fs::path dir = BinaryDir() / "test_scratch" / ("voice_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "admin.token") << kAdmin;
  std::string yaml = "server:\n  bind: 127.0.0.1\n  port: " + std::to_string(FreeTcpPort()) +
                     "\n  stats_interval_s: 0\n  send_buffer_bytes: 4096\n  admin_token_file: " +
                     (dir / "admin.token").string() +
                     "\nrender:\n  width: 128\n  height: 128\n  fps: 30\nencode:\n  jpeg: false\n"
                     "rooms:\n  - id: meeting\n    avatars:\n      - id: speaker\n      - id: "
                     "listener\n";
  auto server = ServerProcess::Start(yaml, dir);
  ASSERT_TRUE(server && server->port() > 0);
  const int port = server->port();

  auto speaker = Join(port, "speaker", kAdmin);
  auto listener = Join(port, "listener", "", v1::CODEC_H264);  // watches video too
  ASSERT_TRUE(speaker && listener);
  // A third participant that subscribes to video and never reads again.
  auto stalled = client::WebSocketClient::Connect("127.0.0.1", port, "/", "splatcast.v1", 3000, 4096);
  ASSERT_TRUE(stalled);
  {
    v1::ClientMessage j;
    j.mutable_join_room()->set_room("meeting");
    j.mutable_join_room()->set_auto_subscribe(v1::CODEC_H264);
    std::string bytes = j.SerializeAsString();
    ASSERT_TRUE((*stalled)->SendBinary(std::span(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size())));
  }
  // And `splatcast client --audio-out` keeps what was said.
  const fs::path ogg = dir / "said.ogg";
  std::string client_out;
  std::thread archiver([&] {
    client_out = RunCommandOutput((BinaryDir() / "tools" / "splatcast").string() + " client ws://127.0.0.1:" +
                                  std::to_string(port) + " --room meeting --seconds 5 --no-decode --audio-out " +
                                  ogg.string() + " 2>&1");
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));

  const auto packets = TonePackets(150);  // 3 s
  std::vector<std::string> got;
  std::vector<int64_t> delay_us;
  std::vector<uint32_t> seqs;
  uint64_t from = 0;
  std::thread reader([&] {
    auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(8);
    while (got.size() < packets.size() && std::chrono::steady_clock::now() < deadline) {
      auto m = listener->WaitFor(v1::ServerMessage::kAudioPacket, 500);
      if (!m) continue;
      const auto& a = m->audio_packet();
      delay_us.push_back(client::SteadyNowUs() - a.capture_time_us());
      seqs.push_back(a.sequence());
      from = a.session_id();
      got.push_back(a.opus());
    }
  });
  auto next = std::chrono::steady_clock::now();
  for (size_t i = 0; i < packets.size(); ++i) {
    ASSERT_TRUE(speaker->Send(Audio(uint32_t(i), packets[i])));
    next += std::chrono::milliseconds(20);
    std::this_thread::sleep_until(next);
  }
  reader.join();

  ASSERT_EQ(got.size(), packets.size()) << "none lost on loopback";
  for (size_t i = 0; i < seqs.size(); ++i) EXPECT_EQ(seqs[i], i) << "in order";
  EXPECT_EQ(from, speaker->welcome().session_id());
  for (size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i], std::string(packets[i].begin(), packets[i].end())) << "forwarded as sent";
  }
  std::sort(delay_us.begin(), delay_us.end());
  double p50 = double(delay_us[delay_us.size() / 2]) / 1000;
  double p99 = double(delay_us[delay_us.size() * 99 / 100]) / 1000;
  double share = ToneShare(got, kToneHz);
  std::printf("voice: %zu/%zu packets in order, speaker -> listener p50 %.2f ms p99 %.2f ms, "
              "440 Hz share of the decoded power %.2f\n",
              got.size(), packets.size(), p50, p99, share);
  EXPECT_LT(p99, 100.0) << "a stalled listener and the video do not delay the voice";
  EXPECT_GT(share, 0.8) << "the listener decodes the tone that was sent";

  archiver.join();
  EXPECT_NE(client_out.find("150 voice packet(s) from 1 speaker(s)"), std::string::npos) << client_out;
  int status = 0;
  std::string probe = RunCommandOutput("ffprobe -v error -show_entries stream=codec_name,sample_rate,channels "
                                       "-show_entries format=duration -of csv=p=0 '" + ogg.string() + "' 2>&1",
                                       &status);
  if (status == 0 || probe.find("not found") == std::string::npos) {
    std::printf("ffprobe said.ogg: %s", probe.c_str());
    EXPECT_NE(probe.find("opus,48000,1"), std::string::npos) << probe;
    double seconds = std::atof(probe.substr(probe.rfind('\n', probe.size() - 2) + 1).c_str());
    EXPECT_NEAR(seconds, 3.0, 0.15) << "150 packets of 20 ms on the capture clock";
  }

  std::string metrics = HttpGet(port, "/metrics");
  EXPECT_GE(MetricValue(metrics, "splatcast_audio_packets_total{result=\"forwarded\"}"), 150);
  EXPECT_GT(MetricValue(metrics, "splatcast_audio_packets_total{result=\"dropped\"}"), 0)
      << "the stalled listener's audio queue dropped its oldest packets";
  EXPECT_EQ(server->Stop(), 0);
}

TEST(ServerVoice, SessionsNotJoinedOrMutedAreRefused) {
  fs::path dir = BinaryDir() / "test_scratch" / ("voice_refused_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "admin.token") << kAdmin;
  std::string yaml = "server:\n  bind: 127.0.0.1\n  port: " + std::to_string(FreeTcpPort()) +
                     "\n  stats_interval_s: 0\n  admin_token_file: " + (dir / "admin.token").string() +
                     "\nrender:\n  width: 64\n  height: 64\n  fps: 15\nencode:\n  jpeg: false\n"
                     "rooms:\n  - id: meeting\n    avatars:\n      - id: speaker\n";
  auto server = ServerProcess::Start(yaml, dir);
  ASSERT_TRUE(server && server->port() > 0);
  const int port = server->port();
  const auto packets = TonePackets(20);

  // Not joined: refused, and nobody hears it.
  auto admin = Join(port, "admin", kAdmin);
  ASSERT_TRUE(admin);
  ViewerOptions o;
  o.port = port;
  o.decode = false;
  auto outsider = Viewer::Connect(o);
  ASSERT_TRUE(outsider);
  ASSERT_TRUE((*outsider)->Send(Audio(0, packets[0])));
  auto e = (*outsider)->WaitFor(v1::ServerMessage::kError, 2000);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->error().code(), v1::Error::CODE_NOT_IN_ROOM);
  EXPECT_FALSE(admin->WaitFor(v1::ServerMessage::kAudioPacket, 300));

  // Muted by the admin: refused (told once a second, not disconnected), and unmuted again.
  auto loud = Join(port, "loud");
  ASSERT_TRUE(loud);
  v1::ClientMessage mute;
  mute.mutable_mute_participant()->set_session_id(loud->welcome().session_id());
  mute.mutable_mute_participant()->set_muted(true);
  v1::ClientMessage by_loud = mute;
  ASSERT_TRUE(loud->Send(by_loud));  // a participant cannot mute anyone
  auto denied = loud->WaitFor(v1::ServerMessage::kError, 2000);
  ASSERT_TRUE(denied);
  EXPECT_EQ(denied->error().code(), v1::Error::CODE_PERMISSION_DENIED);
  ASSERT_TRUE(admin->Send(mute));
  bool shown = false;
  for (int i = 0; i < 10 && !shown; ++i) {
    auto rs = admin->WaitFor(v1::ServerMessage::kRoomState, 500);
    if (!rs) continue;
    for (const auto& vi : rs->room_state().viewers()) shown |= vi.name() == "loud" && vi.muted();
  }
  EXPECT_TRUE(shown) << "RoomState shows who is muted";
  size_t errors_before = loud->errors().size();
  for (uint32_t i = 0; i < 20; ++i) {
    ASSERT_TRUE(loud->Send(Audio(i, packets[i])));
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_FALSE(admin->WaitFor(v1::ServerMessage::kAudioPacket, 300)) << "nobody hears a muted one";
  (void)loud->WaitFor(v1::ServerMessage::kPong, 200);  // collect its errors
  size_t told = 0;
  for (size_t i = errors_before; i < loud->errors().size(); ++i) {
    told += loud->errors()[i].code() == v1::Error::CODE_PERMISSION_DENIED;
  }
  EXPECT_GE(told, 1u);
  EXPECT_LE(told, 2u) << "once a second, not once a packet";
  EXPECT_FALSE(loud->socket().closed());
  mute.mutable_mute_participant()->set_muted(false);
  ASSERT_TRUE(admin->Send(mute));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  ASSERT_TRUE(loud->Send(Audio(21, packets[0])));
  EXPECT_TRUE(admin->WaitFor(v1::ServerMessage::kAudioPacket, 2000)) << "unmuted: heard again";
  EXPECT_EQ(server->Stop(), 0);
}

}  // namespace
}  // namespace splatcast::test
