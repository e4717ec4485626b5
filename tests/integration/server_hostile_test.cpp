// One hostile or careless participant against a real splatcastd: floods of well-formed messages,
// names that end inside a character, connections that never join, a replay too big to parse on
// the network thread, admin rights that outlive their token. Everyone else must keep watching.
//
// The viewers read through paced ~1 Mbit/s links with small receive buffers: a viewer that reads
// loopback at full speed would hide a server that sends them too much.
#include <gtest/gtest.h>
#include <signal.h>
#include <splatcast/client/viewer.h>
#include <splatcast/client/websocket_client.h>
#include <splatcast/core/text.h>
#include <splatcast/dataset/sequence.h>
#include <splatcast/test/support.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "server_process.h"

namespace splatcast::test {
namespace {

namespace fs = std::filesystem;
using client::Viewer;
using client::ViewerOptions;
using Clock = std::chrono::steady_clock;

constexpr int64_t kLinkBytesPerS = 125'000;  // ~1 Mbit/s

fs::path ScratchDir(const std::string& name) {
  fs::path dir = BinaryDir() / "test_scratch" / (name + "_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "recordings");
  return dir;
}

// A meeting room with one synthetic avatar streaming 256x256 at 30 FPS, ~300 kbit/s.
std::string MeetingConfig(const fs::path& dir, const std::string& server_extra = "") {
  return "server:\n  bind: 127.0.0.1\n  port: " + std::to_string(FreeTcpPort()) +
         "\n  stats_interval_s: 0\n  stall_timeout_ms: 4000\n" + server_extra +
         "render:\n  width: 256\n  height: 256\n  fps: 30\nencode:\n  bitrate_kbps: 300\n  jpeg: "
         "false\n"
         "recording:\n  dir: " +
         (dir / "recordings").string() +
         "\nrooms:\n  - id: meeting\n    avatars:\n      - id: speaker\n";
}

std::unique_ptr<Viewer> Connect(int port, const std::string& name = "viewer", int64_t read_rate = 0,
                                const std::string& admin = "") {
  ViewerOptions o;
  o.port = port;
  o.name = name;
  o.decode = false;
  o.admin_token = admin;
  o.read_bytes_per_s = read_rate;
  o.recv_buffer_bytes = read_rate ? 16 * 1024 : 0;
  auto v = Viewer::Connect(o);
  return v ? std::move(*v) : nullptr;
}

// 20 viewers on paced links watch the stream while `attack` runs. A frame counts as kept when it
// arrives within kOnTimeUs of being sent: behind a backlog of room state, frames that arrive
// seconds late are as lost as dropped ones. The share is over the frames the server encoded
// meanwhile (from /metrics), and a viewer counts as connected when the server has not closed it
// a second after the attack.
constexpr int64_t kOnTimeUs = 500'000;
const char kEncoded[] =
    "splatcast_frames_encoded_total{avatar=\"speaker\",stream=\"1\",codec=\"h264\"}";

struct Watch {
  int connected_at_end = 0;
  double worst_share = 1;
  double mean_share = 0;
  bool names_valid = true;
};

Watch WatchWhile(int port, const std::function<void()>& attack, int viewers = 20) {
  struct PerViewer {
    bool connected = false;
    uint64_t on_time = 0;
    bool names_valid = true;
  };
  std::vector<PerViewer> results(static_cast<size_t>(viewers));
  std::atomic<int> ready{0};
  std::atomic<int> phase{0};  // 0 settling, 1 attack, 2 after
  std::vector<std::thread> threads;
  for (int i = 0; i < viewers; ++i) {
    threads.emplace_back([&, i] {
      PerViewer& r = results[size_t(i)];
      auto v = Connect(port, "watcher-" + std::to_string(i), kLinkBytesPerS);
      if (!v || !v->Join("meeting", "", v1::CODEC_H264)) {
        ++ready;
        return;
      }
      auto deadline = Clock::now() + std::chrono::seconds(10);  // settle on the first keyframe
      while (Clock::now() < deadline) {
        auto f = v->Next(500);
        if (!f) break;
        if (*f && (*f)->keyframe) break;
      }
      ++ready;
      while (phase.load() < 2) {
        auto f = v->Next(100);
        if (!f) return;  // closed (or a RoomState our strict decoder refused)
        for (const auto& vi : v->room_state().viewers())
          r.names_valid &= core::IsValidUtf8(vi.name());
        if (*f && phase.load() == 1 && (*f)->receive_us - (*f)->send_time_us < kOnTimeUs)
          ++r.on_time;
      }
      for (auto until = Clock::now() + std::chrono::seconds(1); Clock::now() < until;) {
        if (!v->Next(100)) return;  // the server closed it (control overflow, stall)
      }
      r.connected = true;
    });
  }
  while (ready.load() < viewers) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  double encoded_before = MetricValue(HttpGet(port, "/metrics"), kEncoded);
  phase.store(1);
  attack();
  // Frames encoded up to now may still be on their way: give them kOnTimeUs before counting.
  double encoded = MetricValue(HttpGet(port, "/metrics"), kEncoded) - encoded_before;
  std::this_thread::sleep_for(std::chrono::microseconds(kOnTimeUs));
  phase.store(2);
  for (auto& t : threads) t.join();
  Watch w;
  for (const auto& r : results) {
    double share = encoded > 0 ? std::min(1.0, double(r.on_time) / encoded) : 0;
    w.connected_at_end += r.connected;
    w.worst_share = std::min(w.worst_share, share);
    w.mean_share += share / viewers;
    w.names_valid &= r.names_valid;
  }
  return w;
}

// Floods `make` messages at ~1000/s for `seconds` from one participant; when the server closes it
// for abuse it reconnects and goes on, as a determined attacker would. Returns reconnects.
int Flood(int port, double seconds, const std::function<v1::ClientMessage(int)>& make,
          uint64_t* rate_limited) {
  int reconnects = 0;
  auto end = Clock::now() + std::chrono::duration<double>(seconds);
  int n = 0;
  while (Clock::now() < end) {
    auto v = Connect(port, "flooder");
    if (!v || !v->Join("meeting", "", v1::CODEC_UNSPECIFIED)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      continue;
    }
    auto next = Clock::now();
    while (Clock::now() < end && !v->socket().closed()) {
      if (!v->Send(make(n++))) break;
      if (n % 50 == 0) (void)v->Next(0);  // notice errors and the close
      next += std::chrono::microseconds(1000);
      std::this_thread::sleep_until(next);
    }
    for (const auto& e : v->errors()) *rate_limited += e.code() == v1::Error::CODE_RATE_LIMITED;
    ++reconnects;
  }
  return reconnects - 1;
}

class HostileRoom : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ScratchDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    server_ = ServerProcess::Start(MeetingConfig(dir_), dir_);
    ASSERT_TRUE(server_ && server_->port() > 0) << (server_ ? server_->Log() : "");
  }
  void TearDown() override {
    if (server_) {
      EXPECT_EQ(server_->Stop(), 0);
    }
  }
  double Metric(const std::string& series) {
    return MetricValue(HttpGet(server_->port(), "/metrics"), series);
  }

  fs::path dir_;
  std::unique_ptr<ServerProcess> server_;
};

TEST_F(HostileRoom, ASetCameraFloodCostsTheOtherViewersNoFrames) {
  uint64_t rate_limited = 0;
  int reconnects = 0;
  Watch w = WatchWhile(server_->port(), [&] {
    reconnects = Flood(
        server_->port(), 5.0,
        [](int i) {
          v1::ClientMessage m;
          m.mutable_set_camera()->set_avatar_id("speaker");
          m.mutable_set_camera()->mutable_camera()->set_yaw_deg(float(i % 90));
          m.mutable_set_camera()->mutable_camera()->set_distance(1.5f);
          return m;
        },
        &rate_limited);
  });
  std::printf(
      "SetCamera flood: %d/20 connected, frames kept worst %.3f mean %.3f; flooder closed %d "
      "times, %llu RATE_LIMITED\n",
      w.connected_at_end, w.worst_share, w.mean_share, reconnects,
      (unsigned long long)rate_limited);
  EXPECT_EQ(w.connected_at_end, 20);
  EXPECT_GE(w.worst_share, 0.9);
  EXPECT_GE(rate_limited, 1u);
  EXPECT_GE(reconnects, 1) << "sustained abuse closes the session";
  EXPECT_GT(Metric("splatcast_rate_limited_messages_total{kind=\"state\"}"), 1000);
  EXPECT_GE(Metric("splatcast_clients_dropped_total{reason=\"rate_limit\"}"), 1);
}

TEST_F(HostileRoom, AJoinRoomFloodCostsTheOtherViewersNoFrames) {
  uint64_t rate_limited = 0;
  int reconnects = 0;
  Watch w = WatchWhile(server_->port(), [&] {
    reconnects = Flood(
        server_->port(), 5.0,
        [](int i) {
          v1::ClientMessage m;
          m.mutable_join_room()->set_room("meeting");
          m.mutable_join_room()->set_name("flood-" + std::to_string(i));
          return m;
        },
        &rate_limited);
  });
  std::printf(
      "JoinRoom flood: %d/20 connected, frames kept worst %.3f mean %.3f; flooder closed %d "
      "times\n",
      w.connected_at_end, w.worst_share, w.mean_share, reconnects);
  EXPECT_EQ(w.connected_at_end, 20);
  EXPECT_GE(w.worst_share, 0.9);
  EXPECT_GE(reconnects, 1);
}

TEST_F(HostileRoom, ANameEndingInsideACharacterLeavesEveryRoomStateValid) {
  const std::string name =
      std::string(63, 'n') + "\xE2\x82\xAC";  // 66 bytes; 64 would split the euro
  Watch w = WatchWhile(
      server_->port(),
      [&] {
        auto v = Connect(server_->port(), name);
        ASSERT_TRUE(v);
        auto snap = v->Join("meeting", "", v1::CODEC_UNSPECIFIED);
        ASSERT_TRUE(snap) << snap.error().ToString();  // our own strict decoder read it
        bool found = false;
        for (const auto& vi : snap->viewers()) {
          EXPECT_TRUE(core::IsValidUtf8(vi.name()));
          found |= vi.name() == std::string(63, 'n');
        }
        EXPECT_TRUE(found) << "cut before the euro sign, not inside it";
        std::this_thread::sleep_for(std::chrono::milliseconds(500));
      },
      3);
  EXPECT_EQ(w.connected_at_end, 3) << "no viewer's decoder quit on the name";
  EXPECT_TRUE(w.names_valid);
}

TEST(HostileConnections, ConnectionsThatNeverJoinAreClosedAndAFreshViewerStillJoins) {
  fs::path dir = ScratchDir("never_join");
  auto server = ServerProcess::Start(
      MeetingConfig(dir, "  join_timeout_s: 2\n  max_sessions: 320\n  max_connections_per_ip: 0\n"),
      dir);
  ASSERT_TRUE(server && server->port() > 0);
  std::vector<std::unique_ptr<client::WebSocketClient>> idle;
  for (int i = 0; i < 300; ++i) {
    auto ws = client::WebSocketClient::Connect("127.0.0.1", server->port());
    ASSERT_TRUE(ws) << i << ": " << ws.error().ToString();
    idle.push_back(std::move(*ws));
  }
  EXPECT_EQ(MetricValue(HttpGet(server->port(), "/metrics"), "splatcast_clients"), 300);
  std::this_thread::sleep_for(std::chrono::milliseconds(3500));
  int closed = 0;
  for (auto& ws : idle) {
    for (int k = 0; k < 4 && !ws->closed(); ++k) (void)ws->Receive(100);  // Welcome, then the close
    closed += ws->closed() && ws->close_code() == 1008;
  }
  EXPECT_EQ(closed, 300);
  std::string metrics = HttpGet(server->port(), "/metrics");
  EXPECT_EQ(MetricValue(metrics, "splatcast_clients_dropped_total{reason=\"join_timeout\"}"), 300);
  auto v = Connect(server->port(), "latecomer");
  ASSERT_TRUE(v);
  EXPECT_TRUE(v->Join("meeting", "", v1::CODEC_H264));
  EXPECT_EQ(server->Stop(), 0);
}

TEST(HostileConnections, OneAddressCannotTakeEverySession) {
  fs::path dir = ScratchDir("per_ip");
  auto server = ServerProcess::Start(MeetingConfig(dir, "  max_connections_per_ip: 10\n"), dir);
  ASSERT_TRUE(server && server->port() > 0);
  std::vector<std::unique_ptr<Viewer>> held;
  for (int i = 0; i < 10; ++i) {
    held.push_back(Connect(server->port()));
    ASSERT_TRUE(held.back()) << i;
  }
  EXPECT_FALSE(Connect(server->port())) << "the 11th from 127.0.0.1 is refused";
  EXPECT_EQ(MetricValue(HttpGet(server->port(), "/metrics"),
                        "splatcast_clients_rejected_total{reason=\"per_ip\"}"),
            1);
  held.pop_back();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_TRUE(Connect(server->port())) << "a slot that frees is usable again";
  EXPECT_EQ(server->Stop(), 0);
}

// Writes a recording of about `mb` megabytes in splatcast's CSV format.
void WriteBigRecording(const fs::path& path, double mb) {
  auto w = dataset::RecordingWriter::Open(path, {});
  ASSERT_TRUE(w) << w.error().ToString();
  arkit::BlendshapeFrame f;
  for (int i = 0; w->bytes_written() < int64_t(mb * 1e6); ++i) {
    for (size_t k = 0; k < f.weights.size(); ++k)
      f.weights[k] = float((i * 7 + int(k) * 13) % 1000) / 1000.f;
    f.timestamp_s = i / 60.0;
    f.receive_time_us = int64_t(i) * 16'667;
    f.sequence = uint64_t(i);
    ASSERT_TRUE(w->Append(f));
  }
  ASSERT_TRUE(w->Close());
}

TEST(HostileReplay, HealthStaysFastWhileA100MbReplayLoads) {
  fs::path dir = ScratchDir("big_replay");
  WriteBigRecording(dir / "recordings" / "big.csv", 100);
  auto server = ServerProcess::Start(MeetingConfig(dir), dir);
  ASSERT_TRUE(server && server->port() > 0);
  auto v = Connect(server->port(), "admin");
  ASSERT_TRUE(v && v->Join("meeting", "", v1::CODEC_UNSPECIFIED));
  v1::ClientMessage m;
  m.mutable_start_replay()->set_avatar_id("speaker");
  m.mutable_start_replay()->set_recording("big.csv");
  auto sent = Clock::now();
  ASSERT_TRUE(v->Send(m));
  std::vector<double> ms;
  bool loaded = false;
  while (Clock::now() - sent < std::chrono::seconds(30)) {
    auto t0 = Clock::now();
    int status = 0;
    HttpGet(server->port(), "/healthz", &status);
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    EXPECT_EQ(status, 200);
    if (server->Log().find("replaying big.csv") != std::string::npos) {
      loaded = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(loaded) << server->Log();
  double load_s = std::chrono::duration<double>(Clock::now() - sent).count();
  std::sort(ms.begin(), ms.end());
  double p99 = ms[std::min(ms.size() - 1, size_t(double(ms.size()) * 0.99))];
  std::printf(
      "100 MB replay loaded in %.1f s; /healthz during it: %zu requests, p50 %.1f ms, p99 %.1f ms, "
      "max %.1f ms\n",
      load_s, ms.size(), ms[ms.size() / 2], p99, ms.back());
  EXPECT_GE(ms.size(), 5u) << "the load took long enough to measure";
  EXPECT_LT(p99, 100.0);
  // Pings keep answering on the same connection too.
  v1::ClientMessage ping;
  ping.mutable_ping()->set_client_time_us(1);
  ASSERT_TRUE(v->Send(ping));
  EXPECT_TRUE(v->WaitFor(v1::ServerMessage::kPong, 1000));
  EXPECT_EQ(server->Stop(), 0);
}

TEST(HostileReplay, AReplayOverTheSizeLimitIsRefusedAtOnce) {
  fs::path dir = ScratchDir("replay_limit");
  WriteBigRecording(dir / "recordings" / "big.csv", 2);
  std::string yaml = MeetingConfig(dir);
  yaml.replace(yaml.find("recording:\n"), 11, "recording:\n  max_replay_mb: 1\n");
  auto server = ServerProcess::Start(yaml, dir);
  ASSERT_TRUE(server && server->port() > 0);
  auto v = Connect(server->port());
  ASSERT_TRUE(v && v->Join("meeting", "", v1::CODEC_UNSPECIFIED));
  v1::ClientMessage m;
  m.set_request_id(9);
  m.mutable_start_replay()->set_avatar_id("speaker");
  m.mutable_start_replay()->set_recording("big.csv");
  ASSERT_TRUE(v->Send(m));
  auto e = v->WaitFor(v1::ServerMessage::kError, 2000);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->request_id(), 9u);
  EXPECT_NE(e->error().message().find("max_replay_mb"), std::string::npos) << e->error().message();
  EXPECT_EQ(server->Stop(), 0);
}

TEST(HostileAdmin, AdminRightsEndWhenTheAdminTokenIsRotated) {
  fs::path dir = ScratchDir("admin_rotation");
  auto write = [&](const std::string& t) { std::ofstream(dir / "admin.token") << t; };
  write("old-admin-token-0123456789");
  auto server = ServerProcess::Start(
      MeetingConfig(dir, "  admin_token_file: " + (dir / "admin.token").string() + "\n"), dir);
  ASSERT_TRUE(server && server->port() > 0);
  auto admin = Connect(server->port(), "admin", 0, "old-admin-token-0123456789");
  ASSERT_TRUE(admin && admin->Join("meeting", "", v1::CODEC_UNSPECIFIED));
  auto record = [&](Viewer& v, bool start) {
    v1::ClientMessage m;
    m.set_request_id(start ? 1 : 2);
    if (start) {
      m.mutable_start_recording()->set_avatar_id("speaker");
    } else {
      m.mutable_stop_recording()->set_avatar_id("speaker");
    }
    EXPECT_TRUE(v.Send(m));
    return bool(
        v.WaitFor(v1::ServerMessage::kRecordingStatus, 2000));  // errors are collected meanwhile
  };
  ASSERT_TRUE(record(*admin, true)) << "the admin token works before the rotation";
  ASSERT_TRUE(record(*admin, false));
  write("new-admin-token-9876543210");
  server->Signal(SIGHUP);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  size_t errors_before = admin->errors().size();
  EXPECT_FALSE(record(*admin, true))
      << "a session that joined with the old token cannot record any more";
  ASSERT_GT(admin->errors().size(), errors_before);
  bool denied =
      std::any_of(admin->errors().begin() + long(errors_before), admin->errors().end(),
                  [](const v1::Error& e) { return e.code() == v1::Error::CODE_PERMISSION_DENIED; });
  EXPECT_TRUE(denied);
  EXPECT_FALSE(admin->socket().closed()) << "it keeps watching";
  auto fresh = Connect(server->port(), "admin2", 0, "new-admin-token-9876543210");
  ASSERT_TRUE(fresh && fresh->Join("meeting", "", v1::CODEC_UNSPECIFIED));
  EXPECT_TRUE(record(*fresh, true)) << "the new token works";
  EXPECT_EQ(MetricValue(HttpGet(server->port(), "/metrics"), "splatcast_admin_revoked_total"), 1);
  EXPECT_EQ(server->Stop(), 0);
}

TEST(HostileManual, ManualControlEndsWhenItsHolderLeaves) {
  fs::path dir = ScratchDir("manual_holder");
  auto server = ServerProcess::Start(MeetingConfig(dir), dir);
  ASSERT_TRUE(server && server->port() > 0);
  auto watcher = Connect(server->port(), "watcher");
  ASSERT_TRUE(watcher && watcher->Join("meeting", "", v1::CODEC_UNSPECIFIED));
  auto holder = Connect(server->port(), "holder");
  ASSERT_TRUE(holder && holder->Join("meeting", "", v1::CODEC_UNSPECIFIED));
  v1::ClientMessage m;
  m.mutable_set_blendshapes()->set_avatar_id("speaker");
  m.mutable_set_blendshapes()->set_override(true);
  (*m.mutable_set_blendshapes()->mutable_weights()->mutable_weights())["jawOpen"] = 1.0f;
  ASSERT_TRUE(holder->Send(m));
  auto wait_holder = [&](const std::string& name) {
    auto deadline = Clock::now() + std::chrono::seconds(3);
    while (Clock::now() < deadline) {
      auto rs = watcher->WaitFor(v1::ServerMessage::kRoomState, 500);
      if (!rs) continue;
      const auto& a = rs->room_state().avatars(0);
      if (a.manual_holder().name() == name && a.manual_override() == !name.empty()) return true;
    }
    return false;
  };
  EXPECT_TRUE(wait_holder("holder")) << "RoomState shows who holds the avatar";
  // Someone else cannot take it (no admin token configured: the holder is respected).
  ASSERT_TRUE(watcher->Send(m));
  auto e = watcher->WaitFor(v1::ServerMessage::kError, 2000);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->error().code(), v1::Error::CODE_PERMISSION_DENIED);
  EXPECT_NE(e->error().message().find("holder"), std::string::npos);
  holder->socket().Close();  // the tab closes
  EXPECT_TRUE(wait_holder("")) << "the avatar goes back to mocap when its holder leaves";
  EXPECT_EQ(server->Stop(), 0);
}

}  // namespace
}  // namespace splatcast::test
