// splatcastd end to end, as a real process on 127.0.0.1: mocap in over UDP (liblo's oscsend and
// `splatcast replay`), H.264 out over WebSocket, decoded here with libavcodec and checked region
// by region; plus hostile input, rooms, recording and fan-out.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <random>
#include <thread>

#include <splatcast/arkit/blendshapes.h>
#include <splatcast/arkit/orders.h>
#include <splatcast/client/viewer.h>
#include <splatcast/dataset/sequence.h>
#include <splatcast/test/support.h>

#include "server_process.h"

namespace splatcast::test {
namespace {

using client::Viewer;
using client::ViewerOptions;

struct Avatar {
  std::string id;
  std::string protocol;  // facecap, vmc, livelink, ifacialmocap
  int udp_port = 0;
};

// One server for the whole suite: one avatar (and listener) per way of driving it.
class ServerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // ctest runs each test in its own process, in parallel: each process gets its own folder.
    dir_ = new std::filesystem::path(BinaryDir() / "test_scratch" /
                                     ("server_integration_" + std::to_string(getpid())));
    std::filesystem::remove_all(*dir_);
    std::filesystem::create_directories(*dir_ / "recordings");
    avatars_ = new std::vector<Avatar>{{"fc_osc", "facecap", 0},  {"vmc_osc", "vmc", 0},
                                       {"fc_replay", "facecap", 0}, {"vmc_replay", "vmc", 0},
                                       {"llf_replay", "livelink", 0}, {"ifm_replay", "ifacialmocap", 0},
                                       {"rec", "facecap", 0},       {"fan", "facecap", 0},
                                       {"replay_dst", "facecap", 0}, {"guarded", "facecap", 0}};
    std::string yaml = "server:\n  bind: 127.0.0.1\n  port: " + std::to_string(FreeTcpPort()) +
                       "\n  stall_timeout_ms: 1500\n  max_protocol_errors: 1000\n  stats_interval_s: 0\n"
                       "render:\n  width: 256\n  height: 256\n  fps: 30\n"
                       "recording:\n  dir: " + (*dir_ / "recordings").string() +
                       "\nrooms:\n  - id: main\n    avatars:\n";
    for (const auto& a : *avatars_) {
      yaml += "      - id: " + a.id + "\n";
      if (a.id == "fan") yaml += "        idle: builtin\n";
    }
    yaml += "  - id: locked\n    token: open-sesame-room\n    avatars:\n      - id: secret\n";
    yaml += "ingest:\n  listeners:\n";
    for (auto& a : *avatars_) {
      a.udp_port = FreeUdpPort();
      yaml += "    - name: " + a.id + "\n      protocol: " + a.protocol + "\n      address: 127.0.0.1\n      port: " +
              std::to_string(a.udp_port) + "\n      avatar: " + a.id + "\n";
      if (a.id == "guarded") yaml += "      allowed_senders: [10.9.9.9]\n";
    }
    server_ = ServerProcess::Start(yaml, *dir_).release();
  }
  static void TearDownTestSuite() {
    if (server_) {
      EXPECT_EQ(server_->Stop(), 0) << "SIGTERM must give a clean exit";
      delete server_;
    }
    delete avatars_;
    delete dir_;
  }
  void SetUp() override {
    ASSERT_TRUE(server_ && server_->port() > 0) << "splatcastd did not start:\n" << (server_ ? server_->Log() : "");
  }

  static const Avatar& Find(const std::string& id) {
    for (const auto& a : *avatars_) {
      if (a.id == id) return a;
    }
    std::abort();
  }

  std::unique_ptr<Viewer> Connect(bool decode = true) {
    ViewerOptions o;
    o.port = server_->port();
    o.decode = decode;
    auto v = Viewer::Connect(o);
    EXPECT_TRUE(v) << v.error().ToString();
    return v ? std::move(*v) : nullptr;
  }

  // Joins "main" and subscribes to one avatar's H.264 stream; returns its stream id.
  uint32_t JoinAndSubscribe(Viewer& v, const std::string& avatar) {
    auto room = v.Join("main", "", v1::CODEC_UNSPECIFIED);
    EXPECT_TRUE(room) << room.error().ToString();
    if (!room) return 0;
    for (const auto& a : room->avatars()) {
      if (a.avatar_id() != avatar) continue;
      for (const auto& s : a.streams()) {
        if (s.codec() == v1::CODEC_H264) {
          EXPECT_TRUE(v.Subscribe(s.stream_id()));
          return s.stream_id();
        }
      }
    }
    ADD_FAILURE() << "no H.264 stream for " << avatar;
    return 0;
  }

  // Waits for a decoded frame that differs from `from` by more than `min_changed` pixels
  // (or any decoded frame when `from` is empty).
  core::Image WaitForChange(Viewer& v, uint32_t stream, const core::Image& from, int64_t min_changed = 200,
                            int timeout_ms = 6000) {
    auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (std::chrono::steady_clock::now() < deadline) {
      auto f = v.Next(200);
      if (!f) {
        ADD_FAILURE() << f.error().ToString();
        return {};
      }
      if (!*f || !(*f)->decoded || (*f)->stream_id != stream) continue;
      const core::Image& img = v.last_image(stream);
      if (from.Empty() || Diff(from, img).changed > min_changed) return img;
    }
    return {};
  }

  static inline std::filesystem::path* dir_ = nullptr;
  static inline std::vector<Avatar>* avatars_ = nullptr;
  static inline ServerProcess* server_ = nullptr;
};

std::string Bin(const std::string& rel) { return (BinaryDir() / rel).string(); }

void Drive(const Avatar& a, const std::vector<std::pair<const char*, float>>& weights, bool replay,
           const std::filesystem::path& dir) {
  ASSERT_TRUE(DriveMocap(a.protocol, a.udp_port, weights, replay, dir));
}

class MocapRegionTest : public ServerTest, public ::testing::WithParamInterface<std::pair<std::string, bool>> {};

// jawOpen changes the mouth (lower centre), eyeBlink_L the subject's left eye (upper right of
// the image, since the camera faces the subject), for every protocol and both senders.
TEST_P(MocapRegionTest, JawOpensMouthAndBlinkClosesLeftEye) {
  auto [avatar_id, replay] = GetParam();
  if (!replay && !HaveOscsend()) GTEST_SKIP() << "oscsend (liblo-tools) not installed";
  const Avatar& a = Find(avatar_id);
  auto v = Connect();
  ASSERT_TRUE(v);
  uint32_t stream = JoinAndSubscribe(*v, a.id);
  core::Image base = WaitForChange(*v, stream, {});
  ASSERT_FALSE(base.Empty()) << "no decoded frame from " << a.id;
  EXPECT_EQ(base.width, 256);

  Drive(a, {{"jawOpen", 1.0f}}, replay, *dir_);
  core::Image jaw = WaitForChange(*v, stream, base);
  ASSERT_FALSE(jaw.Empty()) << a.id << ": jawOpen never changed the picture\n" << server_->Log();
  DiffRegion d = Diff(base, jaw);
  EXPECT_GT(d.cy, 0.55) << a.id << ": jawOpen changed pixels centred at y=" << d.cy;
  EXPECT_NEAR(d.cx, 0.5, 0.12) << a.id;
  EXPECT_GT(d.bottom, 20 * d.top) << a.id;

  Drive(a, {{"jawOpen", 0.0f}, {"eyeBlinkLeft", 1.0f}}, replay, *dir_);
  core::Image blink = WaitForChange(*v, stream, jaw);
  ASSERT_FALSE(blink.Empty()) << a.id << ": eyeBlinkLeft never changed the picture";
  // Wait for the picture to settle (the jaw closing and the blink may land in separate frames).
  for (int i = 0; i < 10; ++i) {
    auto f = v->Next(100);
    ASSERT_TRUE(f);
  }
  blink = v->last_image(stream);
  DiffRegion e = Diff(base, blink);
  EXPECT_GT(e.changed, 100) << a.id;
  EXPECT_LT(e.cy, 0.5) << a.id << ": eyeBlinkLeft changed pixels centred at y=" << e.cy;
  EXPECT_GT(e.cx, 0.5) << a.id << ": the subject's left eye is on the image's right";
  EXPECT_GT(e.right, 10 * e.left) << a.id;
  EXPECT_GT(e.top, 10 * e.bottom) << a.id << ": the mouth must be back to neutral";
}

INSTANTIATE_TEST_SUITE_P(Protocols, MocapRegionTest,
                         ::testing::Values(std::pair<std::string, bool>{"fc_osc", false},
                                           std::pair<std::string, bool>{"vmc_osc", false},
                                           std::pair<std::string, bool>{"fc_replay", true},
                                           std::pair<std::string, bool>{"vmc_replay", true},
                                           std::pair<std::string, bool>{"llf_replay", true},
                                           std::pair<std::string, bool>{"ifm_replay", true}),
                         [](const auto& param_info) { return param_info.param.first; });

TEST_F(ServerTest, StreamIsLowLatencyH264WithIdrFirst) {
  auto v = Connect();
  ASSERT_TRUE(v);
  uint32_t stream = JoinAndSubscribe(*v, "fc_osc");
  auto first = v->Next(3000);
  ASSERT_TRUE(first && *first);
  EXPECT_TRUE((*first)->keyframe) << "a subscription starts at an IDR";
  EXPECT_TRUE((*first)->decoded) << "low delay: the first IDR decodes at once";
  const auto& cfg = v->stream_configs().at(stream);
  EXPECT_EQ(cfg.codec_string().rfind("avc1.", 0), 0u) << cfg.codec_string();
  EXPECT_EQ(cfg.codec_string().size(), 11u);
  int frames = 0;
  while (frames < 20) {
    auto f = v->Next(2000);
    ASSERT_TRUE(f && *f);
    EXPECT_TRUE((*f)->decoded) << "every frame decodes immediately (no reordering)";
    ++frames;
  }
  EXPECT_EQ(v->counters().at(stream).gaps, 0u);
}

TEST_F(ServerTest, MalformedPacketsAreCountedAndServingContinues) {
  std::mt19937 rng(7);
  for (const auto& a : *avatars_) {
    for (int i = 0; i < 5; ++i) {
      std::vector<uint8_t> junk(1 + rng() % 600);
      for (auto& b : junk) b = uint8_t(rng());
      ASSERT_TRUE(SendUdp(a.udp_port, junk.data(), junk.size()));
    }
  }
  const char truncated_osc[] = "/W\0\0,if\0\0\0\0";  // arguments missing
  ASSERT_TRUE(SendUdp(Find("fc_osc").udp_port, truncated_osc, sizeof(truncated_osc) - 1));
  const char bad_ifm[] = "jawOpen-abc|mouthSmile_L-|=head#nan,1,2";
  ASSERT_TRUE(SendUdp(Find("ifm_replay").udp_port, bad_ifm, sizeof(bad_ifm) - 1));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  std::string metrics = HttpGet(server_->port(), "/metrics");
  for (const auto& a : *avatars_) {
    if (a.id == "guarded") continue;  // its allowlist refuses 127.0.0.1 before any parsing
    double errors = MetricValue(metrics, "splatcast_ingest_errors_total{listener=\"" + a.id + "\",protocol=\"" + a.protocol + "\",reason=\"parse\"}");
    EXPECT_GE(errors, 1) << a.id << " did not count its malformed datagrams\n" << metrics.substr(0, 0);
  }
  auto v = Connect();
  ASSERT_TRUE(v);
  uint32_t stream = JoinAndSubscribe(*v, "fc_osc");
  EXPECT_FALSE(WaitForChange(*v, stream, {}).Empty()) << "server stopped serving after malformed packets";
}

TEST_F(ServerTest, HostileWebSocketMessagesGetErrorsOrCloses) {
  auto v = Connect();
  ASSERT_TRUE(v);
  // Not a protobuf.
  std::vector<uint8_t> junk = {0xff, 0xff, 0xff, 0xff, 0x0f, 0x01, 0x02};
  ASSERT_TRUE(v->socket().SendBinary(junk));
  auto e1 = v->WaitFor(v1::ServerMessage::kError, 2000);
  ASSERT_TRUE(e1) << e1.error().ToString();
  EXPECT_EQ(e1->error().code(), v1::Error::CODE_BAD_MESSAGE);
  // Text frames are refused.
  ASSERT_TRUE(v->socket().SendText("{\"join\":\"main\"}"));
  auto e2 = v->WaitFor(v1::ServerMessage::kError, 2000);
  ASSERT_TRUE(e2);
  EXPECT_EQ(e2->error().code(), v1::Error::CODE_BAD_MESSAGE);
  EXPECT_NE(e2->error().message().find("text"), std::string::npos) << e2->error().message();
  // Unknown room, bad token.
  auto r1 = v->Join("no-such-room", "");
  ASSERT_FALSE(r1);
  EXPECT_EQ(v->errors().back().code(), v1::Error::CODE_UNKNOWN_ROOM);
  EXPECT_NE(v->errors().back().message().find("no-such-room"), std::string::npos);
  auto r2 = v->Join("locked", "wrong");
  ASSERT_FALSE(r2);
  EXPECT_EQ(v->errors().back().code(), v1::Error::CODE_PERMISSION_DENIED);
  auto r3 = v->Join("locked", "open-sesame-room", v1::CODEC_UNSPECIFIED);
  ASSERT_TRUE(r3) << r3.error().ToString();
  // A stream of another room.
  uint32_t foreign = 1;  // the first avatar of "main"
  ASSERT_TRUE(v->Subscribe(foreign));
  auto e3 = v->WaitFor(v1::ServerMessage::kError, 2000);
  ASSERT_TRUE(e3);
  EXPECT_EQ(e3->error().code(), v1::Error::CODE_UNKNOWN_STREAM);
  // Bad camera values and unknown blendshape names.
  v1::ClientMessage cam;
  cam.mutable_set_camera()->set_avatar_id("secret");
  cam.mutable_set_camera()->mutable_camera()->set_pitch_deg(std::nanf(""));
  ASSERT_TRUE(v->Send(cam));
  auto e4 = v->WaitFor(v1::ServerMessage::kError, 2000);
  ASSERT_TRUE(e4);
  EXPECT_EQ(e4->error().code(), v1::Error::CODE_INVALID_ARGUMENT);
  v1::ClientMessage bs;
  bs.mutable_set_blendshapes()->set_avatar_id("secret");
  bs.mutable_set_blendshapes()->set_override(true);
  (*bs.mutable_set_blendshapes()->mutable_weights()->mutable_weights())["notAShape"] = 1;
  ASSERT_TRUE(v->Send(bs));
  auto e5 = v->WaitFor(v1::ServerMessage::kError, 2000);
  ASSERT_TRUE(e5);
  EXPECT_NE(e5->error().message().find("notAShape"), std::string::npos);
  // Replay outside the recording directory.
  v1::ClientMessage rp;
  rp.mutable_start_replay()->set_avatar_id("secret");
  rp.mutable_start_replay()->set_recording("../../etc/passwd");
  ASSERT_TRUE(v->Send(rp));
  auto e6 = v->WaitFor(v1::ServerMessage::kError, 2000);
  ASSERT_TRUE(e6);
  EXPECT_EQ(e6->error().code(), v1::Error::CODE_INVALID_ARGUMENT);
  // Still alive: ping.
  v1::ClientMessage ping;
  ping.mutable_ping()->set_client_time_us(42);
  ASSERT_TRUE(v->Send(ping));
  auto pong = v->WaitFor(v1::ServerMessage::kPong, 2000);
  ASSERT_TRUE(pong);
  EXPECT_EQ(pong->pong().client_time_us(), 42);

  // Oversized: closed with 1009.
  auto big = Connect(false);
  ASSERT_TRUE(big);
  std::vector<uint8_t> huge(200 * 1024, 0x08);
  ASSERT_TRUE(big->socket().SendBinary(huge));
  auto closed = big->socket().Receive(3000);
  while (closed) closed = big->socket().Receive(3000);
  EXPECT_TRUE(big->socket().closed()) << closed.error().ToString();
  EXPECT_EQ(big->socket().close_code(), 1009);
  // Broken framing (reserved opcode 3): the connection is closed.
  auto raw = Connect(false);
  ASSERT_TRUE(raw);
  const uint8_t bad_frame[] = {0x83, 0x82, 1, 2, 3, 4, 5, 6};
  ASSERT_TRUE(raw->socket().SendRaw(bad_frame));
  auto gone = raw->socket().Receive(3000);
  while (gone) gone = raw->socket().Receive(3000);
  EXPECT_TRUE(raw->socket().closed());
  // Plain HTTP garbage on the same port.
  int status = 0;
  HttpGet(server_->port(), "/../../etc/passwd", &status);
  EXPECT_NE(status, 200);

  std::string metrics = HttpGet(server_->port(), "/metrics");
  EXPECT_GE(MetricValue(metrics, "splatcast_protocol_errors_total{reason=\"parse\"}"), 1);
  EXPECT_GE(MetricValue(metrics, "splatcast_protocol_errors_total{reason=\"text\"}"), 1);
  EXPECT_GE(MetricValue(metrics, "splatcast_protocol_errors_total{reason=\"unknown_room\"}"), 1);
  EXPECT_GE(MetricValue(metrics, "splatcast_protocol_errors_total{reason=\"bad_token\"}"), 1);
  EXPECT_GE(MetricValue(metrics, "splatcast_clients_dropped_total{reason=\"oversized_message\"}"), 1);
  // And the server keeps serving.
  auto w = Connect();
  ASSERT_TRUE(w);
  uint32_t stream = JoinAndSubscribe(*w, "fc_osc");
  EXPECT_FALSE(WaitForChange(*w, stream, {}).Empty());
  int hs = 0;
  EXPECT_EQ(HttpGet(server_->port(), "/healthz", &hs), "ok\n");
  EXPECT_EQ(hs, 200);
}

TEST_F(ServerTest, JoinAndLeaveAreBroadcast) {
  auto a = Connect(false);
  ASSERT_TRUE(a);
  ASSERT_TRUE(a->Join("main", "", v1::CODEC_UNSPECIFIED));
  ViewerOptions o;
  o.port = server_->port();
  o.name = "bob";
  auto b = Viewer::Connect(o);
  ASSERT_TRUE(b);
  auto snap = (*b)->Join("main", "", v1::CODEC_UNSPECIFIED);
  ASSERT_TRUE(snap);
  EXPECT_GE(snap->viewers_size(), 2);
  EXPECT_EQ(snap->avatars_size(), int(avatars_->size()));
  // Changes within 100 ms of each other arrive as one EVENT_CHANGED snapshot; a lone one names
  // its viewer.
  auto has_bob = [](const v1::RoomState& rs) {
    return std::any_of(rs.viewers().begin(), rs.viewers().end(), [](const auto& v) { return v.name() == "bob"; });
  };
  while (true) {
    auto joined = a->WaitFor(v1::ServerMessage::kRoomState, 2000);
    ASSERT_TRUE(joined) << "no broadcast with bob in it";
    const auto& rs = joined->room_state();
    if (!has_bob(rs)) continue;
    if (rs.event() == v1::RoomState::EVENT_VIEWER_JOINED) {
      EXPECT_EQ(rs.viewer().name(), "bob");
    }
    EXPECT_TRUE(rs.event() == v1::RoomState::EVENT_VIEWER_JOINED || rs.event() == v1::RoomState::EVENT_CHANGED);
    break;
  }
  (*b)->socket().Close();
  while (true) {
    auto left = a->WaitFor(v1::ServerMessage::kRoomState, 2000);
    ASSERT_TRUE(left) << "no broadcast without bob";
    const auto& rs = left->room_state();
    if (has_bob(rs)) continue;
    if (rs.event() == v1::RoomState::EVENT_VIEWER_LEFT) {
      EXPECT_EQ(rs.viewer().name(), "bob");
    }
    EXPECT_TRUE(rs.event() == v1::RoomState::EVENT_VIEWER_LEFT || rs.event() == v1::RoomState::EVENT_CHANGED);
    break;
  }
}

TEST_F(ServerTest, RecordingIsFlushedWhileRunningAndReplaysOntoAnAvatar) {
  if (!HaveOscsend()) GTEST_SKIP() << "oscsend not installed";
  auto v = Connect();
  ASSERT_TRUE(v);
  uint32_t rec_stream = JoinAndSubscribe(*v, "rec");
  v1::ClientMessage start;
  start.mutable_start_recording()->set_avatar_id("rec");
  ASSERT_TRUE(v->Send(start));
  auto st = v->WaitFor(v1::ServerMessage::kRecordingStatus, 2000);
  ASSERT_TRUE(st) << st.error().ToString();
  ASSERT_TRUE(st->recording_status().active());
  std::string path = st->recording_status().path();
  const Avatar& rec = Find("rec");
  for (int i = 0; i < 8; ++i) {
    std::string cmd = "oscsend 127.0.0.1 " + std::to_string(rec.udp_port) + " /W if " +
                      std::to_string(FaceCapIndex("jawOpen")) + " " + std::to_string(i / 8.0);
    ASSERT_EQ(RunCommand(cmd), 0);
    // Face Cap commits a frame 8 ms after its last message: pause so each send is one frame.
    std::this_thread::sleep_for(std::chrono::milliseconds(40));
  }
  // Without stopping: the rows reach the disk within about a second.
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));
  auto rows = dataset::ReadSequence(path);
  ASSERT_TRUE(rows) << rows.error().ToString();
  EXPECT_GE(rows->size(), 4u) << "recording not flushed continuously";
  v1::ClientMessage stop;
  stop.mutable_stop_recording()->set_avatar_id("rec");
  ASSERT_TRUE(v->Send(stop));
  auto done = v->WaitFor(v1::ServerMessage::kRecordingStatus, 2000);
  ASSERT_TRUE(done);
  EXPECT_FALSE(done->recording_status().active());
  EXPECT_GE(done->recording_status().frames_written(), 4u);
  auto all = dataset::ReadSequence(path);
  ASSERT_TRUE(all);
  EXPECT_NEAR(all->back().weights[size_t(Canonical("jawOpen"))], 7 / 8.0, 1e-4);

  // Replay it live onto another avatar: its mouth opens.
  uint32_t other = JoinAndSubscribe(*v, "replay_dst");  // re-join keeps it simple: one stream
  (void)rec_stream;
  core::Image before = WaitForChange(*v, other, {});
  ASSERT_FALSE(before.Empty());
  v1::ClientMessage rp;
  rp.mutable_start_replay()->set_avatar_id("replay_dst");
  rp.mutable_start_replay()->set_recording(std::filesystem::path(path).filename().string());
  rp.mutable_start_replay()->set_loop(true);
  ASSERT_TRUE(v->Send(rp));
  bool opened = false;
  for (int i = 0; i < 60 && !opened; ++i) {
    auto f = v->Next(100);
    ASSERT_TRUE(f);
    if (*f && (*f)->decoded) {
      DiffRegion d = Diff(before, v->last_image(other));
      opened = d.changed > 200 && d.cy > 0.55;
    }
  }
  EXPECT_TRUE(opened) << "replayed recording did not open the mouth";
}

TEST_F(ServerTest, ManyViewersOneEncodeAndAStalledViewerHurtsNobody) {
  // One stalled viewer: subscribes and never reads again.
  ViewerOptions so;
  so.port = server_->port();
  so.decode = false;
  so.recv_buffer_bytes = 4096;
  auto stalled = Viewer::Connect(so);
  ASSERT_TRUE(stalled);
  JoinAndSubscribe(**stalled, "fan");
  constexpr int kViewers = 16;
  std::vector<std::unique_ptr<Viewer>> viewers;
  std::vector<uint32_t> streams;
  for (int i = 0; i < kViewers; ++i) {
    viewers.push_back(Connect(false));
    ASSERT_TRUE(viewers.back());
    streams.push_back(JoinAndSubscribe(*viewers.back(), "fan"));
  }
  std::atomic<int> failures{0};
  std::vector<std::thread> threads;
  for (int i = 0; i < kViewers; ++i) {
    threads.emplace_back([&, i] {
      auto end = std::chrono::steady_clock::now() + std::chrono::seconds(3);
      while (std::chrono::steady_clock::now() < end) {
        if (!viewers[size_t(i)]->Next(500)) ++failures;
      }
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(failures.load(), 0);
  for (int i = 0; i < kViewers; ++i) {
    const auto& c = viewers[size_t(i)]->counters().at(streams[size_t(i)]);
    uint64_t span = c.last_id - c.first_id + 1;
    EXPECT_GE(c.frames, 60u) << "viewer " << i;
    EXPECT_GE(double(c.frames) / double(span), 0.99) << "viewer " << i << " missed " << c.gaps << " of " << span;
  }
  std::string metrics = HttpGet(server_->port(), "/metrics");
  double encoded = MetricValue(metrics, "splatcast_frames_encoded_total{avatar=\"fan\",stream=\"" +
                                            std::to_string(streams[0]) + "\",codec=\"h264\"}");
  double rendered = MetricValue(metrics, "splatcast_frames_rendered_total{avatar=\"fan\"}");
  EXPECT_GT(encoded, 0);
  EXPECT_LE(encoded, rendered) << "one encode per rendered frame, however many viewers";
}

TEST_F(ServerTest, HealthReadinessAndMetrics) {
  int status = 0;
  EXPECT_EQ(HttpGet(server_->port(), "/healthz", &status), "ok\n");
  EXPECT_EQ(status, 200);
  EXPECT_EQ(HttpGet(server_->port(), "/readyz", &status), "ready\n");
  EXPECT_EQ(status, 200);
  std::string m = HttpGet(server_->port(), "/metrics", &status);
  EXPECT_EQ(status, 200);
  for (const char* name : {"splatcast_clients ", "splatcast_frames_rendered_total{avatar=\"fc_osc\"}",
                           "splatcast_mocap_to_send_seconds_bucket", "splatcast_ingest_datagrams_total{listener=\"fc_osc\"",
                           "splatcast_queue_bytes ", "splatcast_video_frames_dropped_total "}) {
    EXPECT_NE(m.find(name), std::string::npos) << name;
  }
  std::string page = HttpGet(server_->port(), "/", &status);
  EXPECT_EQ(status, 200);
  EXPECT_NE(page.find("<html"), std::string::npos);
}

// The default view is reported as the camera it is (1 m, 20 degrees), not as zeros a client
// would have to guess (it guessed 0.6 m, so "zoom out" zoomed in); a zero in SetCamera is stored
// as the default it stands for.
TEST_F(ServerTest, RoomStateCarriesTheEffectiveCamera) {
  auto v = Connect(false);
  ASSERT_TRUE(v);
  auto room = v->Join("main", "", v1::CODEC_UNSPECIFIED);
  ASSERT_TRUE(room);
  const v1::AvatarInfo* fan = nullptr;
  for (const auto& a : room->avatars()) {
    if (a.avatar_id() == "fan") fan = &a;
  }
  ASSERT_TRUE(fan);
  EXPECT_FLOAT_EQ(fan->camera().distance(), 1.0f);
  EXPECT_FLOAT_EQ(fan->camera().fov_deg(), 20.0f);
  v1::ClientMessage m;
  auto* c = m.mutable_set_camera();
  c->set_avatar_id("fan");
  c->mutable_camera()->set_yaw_deg(30);
  ASSERT_TRUE(v->Send(m));
  for (;;) {
    auto rs = v->WaitFor(v1::ServerMessage::kRoomState, 3000);
    ASSERT_TRUE(rs) << "no RoomState with the new camera";
    for (const auto& a : rs->room_state().avatars()) {
      if (a.avatar_id() != "fan" || a.camera().yaw_deg() != 30) continue;
      EXPECT_FLOAT_EQ(a.camera().distance(), 1.0f) << "0 is stored as the default distance";
      EXPECT_FLOAT_EQ(a.camera().fov_deg(), 20.0f);
      return;
    }
  }
}

// Stats.rtt_us is the round trip the client reported in its last Ping (docs/protocol.md).
TEST_F(ServerTest, StatsCarryTheRoundTripTheClientReported) {
  auto v = Connect(false);
  ASSERT_TRUE(v);
  ASSERT_TRUE(v->Join("main", "", v1::CODEC_UNSPECIFIED));
  v1::ClientMessage m;
  m.mutable_ping()->set_client_time_us(1);
  m.mutable_ping()->set_last_rtt_us(4321);
  ASSERT_TRUE(v->Send(m));
  auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(6);
  while (std::chrono::steady_clock::now() < deadline) {
    auto st = v->WaitFor(v1::ServerMessage::kStats, 3000);
    ASSERT_TRUE(st) << "no Stats";
    if (st->stats().rtt_us() == 4321) return;
  }
  ADD_FAILURE() << "Stats.rtt_us never showed the reported 4321 us";
}

// MocapStatus: on join the room's listeners with the port and address to type into the app;
// then every second the live status: a phone (`splatcast replay`) shows as DRIVER_PHONE with its
// address and packet rate, and 2 s after it stops the avatar is no longer "live".
TEST_F(ServerTest, MocapStatusListsListenersAndFollowsAPhone) {
  auto v = Connect(false);
  ASSERT_TRUE(v);
  ASSERT_TRUE(v->Join("main", "", v1::CODEC_UNSPECIFIED));
  auto first = v->WaitFor(v1::ServerMessage::kMocapStatus, 1500);
  ASSERT_TRUE(first) << "no MocapStatus right after the join";
  const Avatar& llf = Find("llf_replay");
  const v1::MocapListener* listener = nullptr;
  for (const auto& l : first->mocap_status().listeners()) {
    if (l.name() == "llf_replay") listener = &l;
    EXPECT_NE(l.name(), "secret") << "listeners of other rooms are not listed";
  }
  ASSERT_TRUE(listener) << first->mocap_status().DebugString();
  EXPECT_EQ(listener->protocol(), "livelink");
  EXPECT_EQ(int(listener->port()), llf.udp_port);
  ASSERT_EQ(listener->hosts_size(), 1);
  EXPECT_EQ(listener->hosts(0), "127.0.0.1") << "the listener's own bind address";
  EXPECT_EQ(listener->avatar_id(), "llf_replay");

  auto driver_of = [](const v1::MocapStatus& s, const std::string& id) {
    for (const auto& a : s.avatars()) {
      if (a.avatar_id() == id) return a.driver();
    }
    return v1::AvatarDriver::DRIVER_UNSPECIFIED;
  };
  std::thread phone([&] { Drive(llf, {{"jawOpen", 1.f}}, true, *dir_); });
  bool live = false, sender_seen = false;
  auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(8);
  while (!(live && sender_seen) && std::chrono::steady_clock::now() < deadline) {
    auto s = v->WaitFor(v1::ServerMessage::kMocapStatus, 2000);
    if (!s) break;
    live |= driver_of(s->mocap_status(), "llf_replay") == v1::AvatarDriver::DRIVER_PHONE;
    for (const auto& l : s->mocap_status().listeners()) {
      if (l.name() != "llf_replay") continue;
      for (const auto& snd : l.senders()) {
        sender_seen |= snd.address() == "127.0.0.1" && snd.frames() > 0 && snd.last_seen_ms_ago() >= 0;
      }
    }
  }
  phone.join();
  EXPECT_TRUE(live) << "the avatar never showed DRIVER_PHONE while the phone sent";
  EXPECT_TRUE(sender_seen) << "the phone's address never showed under its listener";
  bool idle = false;
  deadline = std::chrono::steady_clock::now() + std::chrono::seconds(6);
  while (!idle && std::chrono::steady_clock::now() < deadline) {
    auto s = v->WaitFor(v1::ServerMessage::kMocapStatus, 2000);
    if (!s) break;
    idle = driver_of(s->mocap_status(), "llf_replay") != v1::AvatarDriver::DRIVER_PHONE;
  }
  EXPECT_TRUE(idle) << "still DRIVER_PHONE seconds after the phone stopped";
}

// A sender the allowlist refuses shows up as refused, with its address, under its listener.
TEST_F(ServerTest, MocapStatusShowsARefusedSender) {
  auto v = Connect(false);
  ASSERT_TRUE(v);
  ASSERT_TRUE(v->Join("main", "", v1::CODEC_UNSPECIFIED));
  const Avatar& g = Find("guarded");  // allowed_senders: [10.9.9.9]; we send from 127.0.0.1
  const char junk[] = "not from the allowed phone";
  auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(6);
  while (std::chrono::steady_clock::now() < deadline) {
    ASSERT_TRUE(SendUdp(g.udp_port, junk, sizeof(junk)));
    auto s = v->WaitFor(v1::ServerMessage::kMocapStatus, 2000);
    ASSERT_TRUE(s);
    for (const auto& l : s->mocap_status().listeners()) {
      if (l.name() != "guarded" || l.unknown_senders() == 0) continue;
      EXPECT_FALSE(l.open_to_anyone());
      EXPECT_EQ(l.last_refused_sender(), "127.0.0.1");
      EXPECT_GE(l.last_refused_ms_ago(), 0);
      EXPECT_EQ(l.senders_size(), 0) << "a refused sender gets no decoder state";
      return;
    }
  }
  ADD_FAILURE() << "the refused datagrams never showed in MocapStatus";
}

// The startup log says which URL to open and lists every mocap listener's UDP port.
TEST_F(ServerTest, StartupLogNamesTheUrlAndTheMocapPorts) {
  std::string log = server_->Log();
  EXPECT_NE(log.find("open http://127.0.0.1:" + std::to_string(server_->port()) + "/ in a browser"), std::string::npos)
      << log;
  for (const auto& a : *avatars_) {
    EXPECT_NE(log.find("UDP 127.0.0.1:" + std::to_string(a.udp_port)), std::string::npos) << a.id << "\n" << log;
  }
  EXPECT_NE(log.find("Live Link Face"), std::string::npos);
}

// `splatcastd --help` says which URL to open and which UDP ports the phone apps use.
TEST(ServerHelp, ListsTheUrlAndTheMocapPorts) {
  auto dir = ScratchDir();
  std::string bin = Bin("server/splatcastd");
  ASSERT_EQ(RunCommand(bin + " --help > " + (dir / "help.txt").string() + " 2>&1"), 0);
  std::ifstream in(dir / "help.txt");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("http://localhost:8080/"), std::string::npos) << text;
  for (const char* s : {"Face Cap 9000", "Live Link Face 11111", "iFacialMocap 49983", "VMC 39539"}) {
    EXPECT_NE(text.find(s), std::string::npos) << s << "\n" << text;
  }
}

TEST(ServerExitCodes, ConfigErrorsStartupFailuresAndUsageAreDistinct) {
  auto dir = ScratchDir();
  std::string bin = Bin("server/splatcastd");
  std::ofstream(dir / "bad.yaml") << "server:\n  prot: 80\nrooms:\n  - id: r\n";
  int st = RunCommand(bin + " --config " + (dir / "bad.yaml").string() + " > " + (dir / "bad.log").string() + " 2>&1");
  EXPECT_EQ(st, 3);
  std::ifstream log(dir / "bad.log");
  std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("server.prot"), std::string::npos) << text;
  EXPECT_EQ(RunCommand(bin + " --no-such-flag > /dev/null 2>&1"), 2);
  // A port already taken: startup failure.
  int port = FreeTcpPort();
  int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(uint16_t(port));
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0);
  ASSERT_EQ(::listen(fd, 1), 0);
  std::ofstream(dir / "ok.yaml") << "server:\n  bind: 127.0.0.1\n  port: " << port << "\nrooms:\n  - id: r\n    avatars:\n      - id: a\n";
  EXPECT_EQ(RunCommand(bin + " --config " + (dir / "ok.yaml").string() + " > /dev/null 2>&1"), 4);
  ::close(fd);
}

}  // namespace
}  // namespace splatcast::test
