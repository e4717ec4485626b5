// splatcastd's operational side, as a real process on 127.0.0.1: signed join tokens and the
// admin token, the mocap sender allowlist and run-time rebinding, readiness tied to capacity,
// SIGTERM draining (clients told, recordings complete, exit 0) and SIGHUP reloading without
// dropping viewers.
#include <gtest/gtest.h>

#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <span>
#include <thread>

#include <splatcast/auth/token.h>
#include <splatcast/client/viewer.h>
#include <splatcast/client/websocket_client.h>
#include <splatcast/dataset/sequence.h>
#include <splatcast/test/support.h>

#include "server_process.h"

namespace splatcast::test {
namespace {

namespace fs = std::filesystem;
using client::Viewer;
using client::ViewerOptions;

constexpr char kKey[] = "0123456789abcdef-test-signing-key";
constexpr char kAdmin[] = "admin-0123456789abcdef";

void WriteText(const fs::path& path, const std::string& text) { std::ofstream(path) << text; }

std::span<const uint8_t> Bytes(const char* s) { return {reinterpret_cast<const uint8_t*>(s), std::strlen(s)}; }

// Small synthetic streams: these tests are about control, not pictures.
std::string ServerSection(int port, const std::string& extra = "") {
  return "server:\n  bind: 127.0.0.1\n  port: " + std::to_string(port) +
         "\n  stats_interval_s: 0\n  max_protocol_errors: 1000\n" + extra +
         "render:\n  width: 64\n  height: 64\n  fps: 15\nencode:\n  jpeg: false\n";
}

std::unique_ptr<Viewer> Connect(int port, const std::string& admin = "", const std::string& path = "/") {
  ViewerOptions o;
  o.port = port;
  o.path = path;
  o.admin_token = admin;
  o.decode = false;
  auto v = Viewer::Connect(o);
  EXPECT_TRUE(v) << v.error().ToString();
  return v ? std::move(*v) : nullptr;
}

// One iFacialMocap datagram (one frame): ARKit weights 0..100.
std::string IfmFrame(int jaw, int blink) {
  return "jawOpen-" + std::to_string(jaw) + "|eyeBlink_L-" + std::to_string(blink) + "|mouthSmile_R-0|";
}

TEST(ServerAccess, SignedTokensOpenOnlyTheirRoomUntilTheyExpire) {
  fs::path dir = ScratchDir();
  WriteText(dir / "room.key", std::string(kKey) + "\n");  // the trailing newline is not key
  std::string yaml = ServerSection(FreeTcpPort()) +
                     "rooms:\n"
                     "  - id: signed\n    token_key_file: " + (dir / "room.key").string() + "\n    avatars: [{id: a}]\n"
                     "  - id: static\n    token: open-sesame-room\n    avatars: [{id: b}]\n"
                     "  - id: open\n    avatars: [{id: c}]\n";
  auto server = ServerProcess::Start(yaml, dir);
  ASSERT_TRUE(server->port() > 0) << server->Log();

  int64_t now = auth::UnixNow();
  auto valid = auth::IssueToken(Bytes(kKey), "signed", now + 600);
  auto expired = auth::IssueToken(Bytes(kKey), "signed", now - 5);
  auto other_room = auth::IssueToken(Bytes(kKey), "static", now + 600);
  auto other_key = auth::IssueToken(Bytes("another-key-of-enough-bytes"), "signed", now + 600);
  ASSERT_TRUE(valid && expired && other_room && other_key);
  std::string tampered = *valid;
  tampered[tampered.size() / 2] = tampered[tampered.size() / 2] == 'A' ? 'B' : 'A';

  auto join = [&](const std::string& room, const std::string& token) {
    auto v = Connect(server->port());
    if (!v) return Result<v1::RoomState>(Unexpected(ErrorCode::kIo, "no connection"));
    return v->Join(room, token, v1::CODEC_UNSPECIFIED);
  };
  EXPECT_TRUE(join("signed", *valid)) << "a fresh signed token opens its room";
  auto refused = [&](const std::string& room, const std::string& token, const std::string& why) {
    auto r = join(room, token);
    ASSERT_FALSE(r) << room << " must refuse: " << why;
    EXPECT_NE(r.error().message.find(why), std::string::npos) << r.error().message;
  };
  refused("signed", *expired, "expired");
  refused("signed", tampered, "");
  refused("signed", *other_room, "room");
  refused("signed", *other_key, "signature");
  refused("signed", "", "needs a token");
  refused("signed", "open-sesame-room", "");
  refused("static", *other_room, "bad token");  // no key on that room: signed tokens mean nothing
  EXPECT_TRUE(join("static", "open-sesame-room"));
  EXPECT_TRUE(join("open", ""));

  std::string metrics = HttpGet(server->port(), "/metrics");
  EXPECT_EQ(MetricValue(metrics, "splatcast_protocol_errors_total{reason=\"bad_token\"}"), 7);
  EXPECT_EQ(server->Stop(), 0);
  std::string log = server->Log();
  EXPECT_NE(log.find("refused"), std::string::npos) << "refusals are logged";
  for (const std::string& secret : {*valid, tampered, *expired, std::string("open-sesame-room"), std::string(kKey)}) {
    EXPECT_EQ(log.find(secret), std::string::npos) << "a token or key reached the log";
  }
}

TEST(ServerAccess, ControlActionsNeedTheAdminTokenAndBindSourceReroutesMocap) {
  fs::path dir = ScratchDir();
  WriteText(dir / "admin.token", kAdmin);
  int udp = FreeUdpPort(), guarded = FreeUdpPort();
  std::string yaml = ServerSection(FreeTcpPort(), "  admin_token_file: " + (dir / "admin.token").string() + "\n") +
                     "recording:\n  dir: " + (dir / "rec").string() + "\n"
                     "rooms:\n  - id: main\n    avatars: [{id: first}, {id: second}]\n"
                     "ingest:\n  listeners:\n    - name: phone\n      protocol: ifacialmocap\n      address: 127.0.0.1\n"
                     "      port: " + std::to_string(udp) + "\n      avatar: first\n"
                     "    - name: guarded\n      protocol: ifacialmocap\n      address: 127.0.0.1\n"
                     "      port: " + std::to_string(guarded) + "\n      avatar: second\n"
                     "      allowed_senders: [\"10.1.2.3\"]\n";
  auto server = ServerProcess::Start(yaml, dir);
  ASSERT_TRUE(server->port() > 0) << server->Log();

  // A viewer without the admin token watches but cannot control.
  auto viewer = Connect(server->port());
  ASSERT_TRUE(viewer && viewer->Join("main", "", v1::CODEC_UNSPECIFIED));
  v1::ClientMessage rec;
  rec.mutable_start_recording()->set_avatar_id("first");
  ASSERT_TRUE(viewer->Send(rec));
  auto denied = viewer->WaitFor(v1::ServerMessage::kError, 3000);
  ASSERT_TRUE(denied) << denied.error().ToString();
  EXPECT_EQ(denied->error().code(), v1::Error::CODE_PERMISSION_DENIED);
  EXPECT_NE(denied->error().message().find("admin token"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "rec")) << "nothing was recorded";

  // A wrong admin token refuses the join itself.
  auto impostor = Connect(server->port(), "admin-guess-0000000000");
  ASSERT_TRUE(impostor);
  auto j = impostor->Join("main", "", v1::CODEC_UNSPECIFIED);
  ASSERT_FALSE(j);
  EXPECT_NE(j.error().message.find("admin token"), std::string::npos) << j.error().message;

  // The admin reroutes the phone from "first" to "second"; its frames then drive "second".
  auto admin = Connect(server->port(), kAdmin);
  ASSERT_TRUE(admin && admin->Join("main", "", v1::CODEC_UNSPECIFIED));
  v1::ClientMessage bind;
  bind.mutable_bind_source()->set_listener("phone");
  bind.mutable_bind_source()->set_avatar_id("second");
  ASSERT_TRUE(admin->Send(bind));
  auto bound = admin->WaitFor(v1::ServerMessage::kSourceBound, 3000);
  ASSERT_TRUE(bound) << bound.error().ToString() << "\n" << server->Log();
  EXPECT_EQ(bound->source_bound().avatar_id(), "second");
  bind.mutable_bind_source()->set_listener("no-such-listener");
  ASSERT_TRUE(admin->Send(bind));
  auto bad = admin->WaitFor(v1::ServerMessage::kError, 3000);
  ASSERT_TRUE(bad);
  EXPECT_NE(bad->error().message().find("no-such-listener"), std::string::npos) << bad->error().message();

  for (int i = 0; i < 10; ++i) {
    std::string f = IfmFrame(40, 0);
    ASSERT_TRUE(SendUdp(udp, f.data(), f.size()));
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::string metrics = HttpGet(server->port(), "/metrics");
  EXPECT_EQ(MetricValue(metrics, "splatcast_mocap_live{avatar=\"second\"}"), 1) << metrics;
  EXPECT_EQ(MetricValue(metrics, "splatcast_mocap_live{avatar=\"first\"}"), 0);

  // The allowlist: 127.0.0.1 is not 10.1.2.3, so the guarded listener counts and drops.
  for (int i = 0; i < 5; ++i) {
    std::string f = IfmFrame(90, 90);
    ASSERT_TRUE(SendUdp(guarded, f.data(), f.size()));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  metrics = HttpGet(server->port(), "/metrics");
  EXPECT_EQ(MetricValue(metrics, "splatcast_ingest_errors_total{listener=\"guarded\",protocol=\"ifacialmocap\",reason=\"unknown_sender\"}"), 5)
      << metrics;
  EXPECT_EQ(MetricValue(metrics, "splatcast_ingest_frames_total{listener=\"guarded\",protocol=\"ifacialmocap\"}"), 0);
  EXPECT_EQ(server->Stop(), 0);
  EXPECT_EQ(server->Log().find(kAdmin), std::string::npos) << "the admin token reached the log";
}

TEST(ServerLifecycle, ReadinessFollowsCapacityAndTheRoomMayRideInTheUrl) {
  fs::path dir = ScratchDir();
  std::string yaml = ServerSection(FreeTcpPort(), "  max_sessions: 4\n  ready_below: 0.5\n") +
                     "rooms:\n  - id: main\n    avatars: [{id: a}]\n";
  auto server = ServerProcess::Start(yaml, dir);
  ASSERT_TRUE(server->port() > 0) << server->Log();
  int status = 0;
  HttpGet(server->port(), "/readyz", &status);
  EXPECT_EQ(status, 200);

  auto first = Connect(server->port(), "", "/?room=main");  // as the web client connects
  ASSERT_TRUE(first && first->Join("main", "", v1::CODEC_UNSPECIFIED));
  auto second = Connect(server->port());
  ASSERT_TRUE(second && second->Join("main", "", v1::CODEC_UNSPECIFIED));
  std::string body = HttpGet(server->port(), "/readyz", &status);
  EXPECT_EQ(status, 503) << "2 of 4 sessions is the ready_below share";
  EXPECT_NE(body.find("capacity"), std::string::npos) << body;
  std::string metrics = HttpGet(server->port(), "/metrics");
  EXPECT_DOUBLE_EQ(MetricValue(metrics, "splatcast_capacity_used_ratio"), 0.5) << metrics;
  EXPECT_EQ(MetricValue(metrics, "splatcast_active_rooms"), 1);
  EXPECT_EQ(MetricValue(metrics, "splatcast_draining"), 0);

  second.reset();
  for (int i = 0; i < 50 && status != 200; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    HttpGet(server->port(), "/readyz", &status);
  }
  EXPECT_EQ(status, 200) << "a session left: ready again";
  EXPECT_EQ(server->Stop(), 0);
}

// One room with avatar "a", recordings in `rec_dir` (plus `recording_keys`), and an
// iFacialMocap phone on `udp` driving "a".
std::string RecordingRoom(const fs::path& rec_dir, const std::string& recording_keys, int udp) {
  return "recording:\n  dir: " + rec_dir.string() + "\n" + recording_keys +
         "rooms:\n  - id: main\n    avatars: [{id: a}]\n"
         "ingest:\n  listeners:\n    - name: phone\n      protocol: ifacialmocap\n      address: 127.0.0.1\n"
         "      port: " + std::to_string(udp) + "\n      avatar: a\n";
}

TEST(ServerLifecycle, SigtermTellsClientsCompletesRecordingsAndExitsZero) {
  fs::path dir = ScratchDir();
  int udp = FreeUdpPort();
  std::string yaml = ServerSection(FreeTcpPort(), "  drain_timeout_s: 10\n") +
                     RecordingRoom(dir / "rec", "  flush_frames: 1000\n", udp);
  auto server = ServerProcess::Start(yaml, dir);
  ASSERT_TRUE(server->port() > 0) << server->Log();
  auto viewer = Connect(server->port());
  ASSERT_TRUE(viewer && viewer->Join("main", "", v1::CODEC_H264));
  v1::ClientMessage rec;
  rec.mutable_start_recording()->set_avatar_id("a");
  ASSERT_TRUE(viewer->Send(rec));
  auto started = viewer->WaitFor(v1::ServerMessage::kRecordingStatus, 3000);
  ASSERT_TRUE(started && started->recording_status().active()) << server->Log();
  fs::path path = started->recording_status().path();

  // 40 frames at ~100 Hz; flush_frames is large, so only the drain can complete the file.
  constexpr int kFrames = 40;
  for (int i = 0; i < kFrames; ++i) {
    std::string f = IfmFrame(i, 100 - i);
    ASSERT_TRUE(SendUdp(udp, f.data(), f.size()));
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));

  auto t0 = std::chrono::steady_clock::now();
  server->Signal(SIGTERM);
  // The client hears why before the close: Error{CODE_SHUTTING_DOWN}, then close code 1001.
  bool told = false;
  while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(5)) {
    auto m = viewer->Next(200);
    if (!m) break;  // closed
  }
  for (const auto& e : viewer->errors()) {
    if (e.code() != v1::Error::CODE_SHUTTING_DOWN) continue;
    told = true;
    // Clients reconnect by themselves: the message must not ask the person to do it.
    EXPECT_EQ(e.message().find("reconnect to continue"), std::string::npos) << e.message();
    EXPECT_NE(e.message().find("reconnect by themselves"), std::string::npos) << e.message();
  }
  EXPECT_TRUE(told) << server->Log();
  EXPECT_EQ(viewer->socket().close_code(), 1001);
  int code = server->Wait(8000);
  auto took = std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - t0);
  EXPECT_EQ(code, 0) << server->Log();
  EXPECT_LT(took.count(), 5000) << "draining one client must be quick";

  auto frames = dataset::ReadSequence(path);
  ASSERT_TRUE(frames) << frames.error().ToString();
  EXPECT_EQ(frames->size(), size_t(kFrames)) << "every frame received before SIGTERM is in the file";
  std::string log = server->Log();
  EXPECT_NE(log.find("recording of 'a' finished: " + std::to_string(kFrames) + " frames"), std::string::npos) << log;
}

// Without an admin token any viewer may record, so the recording folder is bounded: a start
// is refused at recording.max_files or recording.max_mb, and a recording that grows past
// max_mb is stopped with what it recorded kept whole.
TEST(ServerLifecycle, RecordingsStayWithinTheirFileAndSizeQuota) {
  fs::path dir = ScratchDir();
  fs::create_directories(dir / "rec");
  WriteText(dir / "rec" / "older.csv", std::string(2000, '#'));
  int udp = FreeUdpPort();
  std::string yaml = ServerSection(FreeTcpPort()) + RecordingRoom(dir / "rec", "  max_files: 4\n  max_mb: 0.03\n", udp);
  auto server = ServerProcess::Start(yaml, dir);
  ASSERT_TRUE(server->port() > 0) << server->Log();
  auto viewer = Connect(server->port());
  ASSERT_TRUE(viewer && viewer->Join("main", "", v1::CODEC_UNSPECIFIED));
  auto record = [&](bool start) {
    v1::ClientMessage m;
    if (start) m.mutable_start_recording()->set_avatar_id("a");
    else m.mutable_stop_recording()->set_avatar_id("a");
    EXPECT_TRUE(viewer->Send(m));
  };

  record(true);  // the 2nd file
  auto first = viewer->WaitFor(v1::ServerMessage::kRecordingStatus, 3000);
  ASSERT_TRUE(first && first->recording_status().active()) << server->Log();
  record(false);
  ASSERT_TRUE(viewer->WaitFor(v1::ServerMessage::kRecordingStatus, 3000));
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));  // a new file name (one per second)
  record(true);  // the 3rd file
  auto second = viewer->WaitFor(v1::ServerMessage::kRecordingStatus, 3000);
  ASSERT_TRUE(second && second->recording_status().active()) << server->Log();
  fs::path path = second->recording_status().path();

  // ~27 KB of room: iFacialMocap rows are ~150 bytes, so 400 frames overflow it. The quota is
  // checked every 100 ms, 20 rows at this rate.
  for (int i = 0; i < 400 && server->Log().find("stopped at recording.max_mb") == std::string::npos; ++i) {
    std::string f = IfmFrame(i % 100, 50);
    ASSERT_TRUE(SendUdp(udp, f.data(), f.size()));
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  std::string log = server->Log();
  ASSERT_NE(log.find("recording of 'a' stopped at recording.max_mb"), std::string::npos) << log;
  auto frames = dataset::ReadSequence(path);
  ASSERT_TRUE(frames) << frames.error().ToString();
  EXPECT_GT(frames->size(), 50u) << "what was recorded before the limit is kept";
  EXPECT_LT(fs::file_size(path), 30'000u + 5'000u) << "the recording stopped near the limit";
  std::string metrics = HttpGet(server->port(), "/metrics");
  EXPECT_EQ(MetricValue(metrics, "splatcast_recording_frames{avatar=\"a\"}"), 0) << "no recording runs";

  // The folder now holds at least max_mb (the stop came when it would pass it), in 3 files.
  record(true);
  auto full = viewer->WaitFor(v1::ServerMessage::kError, 3000);
  ASSERT_TRUE(full) << full.error().ToString();
  EXPECT_NE(full->error().message().find("recording.max_mb reached"), std::string::npos) << full->error().message();
  // Room again, but 4 (small) files.
  fs::remove(path);
  WriteText(dir / "rec" / "note-1.txt", "x");
  WriteText(dir / "rec" / "note-2.txt", "x");
  record(true);
  full = viewer->WaitFor(v1::ServerMessage::kError, 3000);
  ASSERT_TRUE(full) << full.error().ToString();
  EXPECT_NE(full->error().message().find("recording.max_files reached (4 files"), std::string::npos)
      << full->error().message();
  size_t files = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir / "rec")) ++files;
  EXPECT_EQ(files, 4u) << "no refused start left a file behind";
  EXPECT_EQ(server->Stop(), 0);
}

// A reader that stops reading: moving JPEG frames fill its socket buffers within a second.
std::string StreamingYaml(int port, const std::string& server_extra) {
  return "server:\n  bind: 127.0.0.1\n  port: " + std::to_string(port) + "\n  stats_interval_s: 0\n" + server_extra +
         "render:\n  width: 256\n  height: 256\n  fps: 30\nencode:\n  jpeg: true\n  jpeg_quality: 90\n"
         "rooms:\n  - id: main\n    avatars: [{id: a, idle: builtin}]\n";
}

std::unique_ptr<client::WebSocketClient> JoinAndStopReading(int port) {
  auto ws = client::WebSocketClient::Connect("127.0.0.1", port, "/", "splatcast.v1", 3000, 4096);
  EXPECT_TRUE(ws) << ws.error().ToString();
  if (!ws) return nullptr;
  v1::ClientMessage j;
  j.mutable_join_room()->set_room("main");
  j.mutable_join_room()->set_auto_subscribe(v1::CODEC_JPEG);
  std::string bytes = j.SerializeAsString();
  EXPECT_TRUE((*ws)->SendBinary({reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()}));
  return std::move(*ws);
}

TEST(ServerFlowControl, AStalledViewerIsDroppedAndTheOthersCarryOn) {
  fs::path dir = ScratchDir();
  auto server = ServerProcess::Start(StreamingYaml(FreeTcpPort(), "  stall_timeout_ms: 1000\n  send_buffer_bytes: 16384\n"), dir);
  ASSERT_TRUE(server->port() > 0) << server->Log();
  auto stuck = JoinAndStopReading(server->port());
  ASSERT_TRUE(stuck);
  auto reader = Connect(server->port());
  ASSERT_TRUE(reader && reader->Join("main", "", v1::CODEC_JPEG));
  int frames = 0;
  auto end = std::chrono::steady_clock::now() + std::chrono::seconds(4);
  while (std::chrono::steady_clock::now() < end) {
    auto f = reader->Next(500);
    ASSERT_TRUE(f) << f.error().ToString();
    frames += *f ? 1 : 0;
  }
  EXPECT_GE(frames, 60) << "the reader kept getting ~30 fps while the other one stalled";
  std::string metrics = HttpGet(server->port(), "/metrics");
  EXPECT_EQ(MetricValue(metrics, "splatcast_clients_dropped_total{reason=\"stalled\"}"), 1) << metrics;
  EXPECT_EQ(MetricValue(metrics, "splatcast_clients"), 1) << "only the reader is left";
  EXPECT_EQ(server->Stop(), 0);
}

TEST(ServerLifecycle, DrainingRefusesNewcomersAndFailsReadinessUntilTheLastClientGoes) {
  fs::path dir = ScratchDir();
  auto server = ServerProcess::Start(StreamingYaml(FreeTcpPort(), "  drain_timeout_s: 4\n  stall_timeout_ms: 60000\n  send_buffer_bytes: 16384\n"), dir);
  ASSERT_TRUE(server->port() > 0) << server->Log();
  // A client that never reads keeps its queue (and so the drain) busy until the deadline.
  auto stuck = JoinAndStopReading(server->port());
  ASSERT_TRUE(stuck);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));

  auto t0 = std::chrono::steady_clock::now();
  server->Signal(SIGTERM);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  int status = 0;
  std::string body = HttpGet(server->port(), "/readyz", &status);
  EXPECT_EQ(status, 503);
  EXPECT_NE(body.find("draining"), std::string::npos) << body;
  EXPECT_EQ(MetricValue(HttpGet(server->port(), "/metrics"), "splatcast_draining"), 1);
  auto late = client::WebSocketClient::Connect("127.0.0.1", server->port(), "/", "splatcast.v1", 2000);
  if (late) {  // the upgrade may complete before the refusal closes it
    auto m = (*late)->Receive(2000);
    EXPECT_FALSE(m) << "a newcomer gets no Welcome while draining";
    EXPECT_EQ((*late)->close_code(), 1001);
  }
  int code = server->Wait(8000);
  auto took = std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - t0);
  EXPECT_EQ(code, 0) << server->Log();
  EXPECT_GE(took.count(), 3500) << "the drain waits for the stuck client up to drain_timeout_s";
  EXPECT_LT(took.count(), 7000) << "and no longer";
  EXPECT_NE(server->Log().find("drain_timeout_s reached"), std::string::npos);
}

TEST(ServerLifecycle, SighupReloadsTokensAndSourcesWithoutDroppingViewers) {
  fs::path dir = ScratchDir();
  fs::path model = dir / "model.npz", avatar = dir / "avatar";
  std::string synth = (BinaryDir() / "tools" / "splatcast").string();
  ASSERT_EQ(RunCommand(synth + " -q synth model --out " + model.string() + " > /dev/null"), 0);
  ASSERT_EQ(RunCommand(synth + " -q synth avatar --model " + model.string() + " --out " + avatar.string() +
                       " --gaussians 2000 > /dev/null"),
            0);
  int port = FreeTcpPort();
  auto config = [&](const std::string& token) {
    return ServerSection(port) + "rooms:\n  - id: main\n    token: " + token +
           "\n    avatars:\n      - id: head\n        source: avatar\n        avatar_dir: " + avatar.string() +
           "\n        model: " + model.string() + "\n";
  };
  std::string yaml = config("before-token-1");
  auto server = ServerProcess::Start(yaml, dir);
  ASSERT_TRUE(server->port() > 0) << server->Log();
  auto viewer = Connect(server->port());
  ASSERT_TRUE(viewer && viewer->Join("main", "before-token-1", v1::CODEC_H264));
  auto first = viewer->Next(3000);
  ASSERT_TRUE(first && *first) << server->Log();

  WriteText(dir / "config.yaml", config("after-token-22"));
  server->Signal(SIGHUP);
  std::string log;
  for (int i = 0; i < 1200 && log.find("reload:") == std::string::npos; ++i) {  // sanitizer builds: seconds
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    log = server->Log();
  }
  EXPECT_NE(log.find("reload: 1 avatar sources rebuilt"), std::string::npos) << log;

  // The viewer that joined with the old token keeps its stream without a reconnect.
  uint32_t last = (*first)->frame_id;
  int more = 0;
  for (int i = 0; i < 40 && more < 10; ++i) {
    auto f = viewer->Next(500);
    ASSERT_TRUE(f) << f.error().ToString() << "\n" << server->Log();
    if (!*f) continue;
    EXPECT_GT((*f)->frame_id, last);
    last = (*f)->frame_id;
    ++more;
  }
  EXPECT_EQ(more, 10) << "frames kept coming after the reload";
  auto old_token = Connect(server->port());
  EXPECT_FALSE(old_token->Join("main", "before-token-1", v1::CODEC_UNSPECIFIED)) << "the old token no longer opens it";
  auto new_token = Connect(server->port());
  EXPECT_TRUE(new_token->Join("main", "after-token-22", v1::CODEC_UNSPECIFIED));
  EXPECT_EQ(server->Stop(), 0);
}

}  // namespace
}  // namespace splatcast::test
