// The Gaussian avatar end to end: splatcastd renders a GaussianAvatars-format avatar on the
// procedural FLAME-format head, a phone drives it over every protocol, and the decoded H.264
// shows the mouth opening for jawOpen and the subject's left eye closing for eyeBlinkLeft.
// Also TLS: HTTPS and WSS with a self-signed certificate.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>

#include <splatcast/client/viewer.h>
#include <splatcast/test/support.h>

#include "server_process.h"

namespace splatcast::test {
namespace {

namespace fs = std::filesystem;

std::string Tool() { return (BinaryDir() / "tools" / "splatcast").string(); }

struct Listener {
  std::string protocol;
  int port = 0;
};

// The next decoded frame of `stream` that differs from `from` in more than `min_changed` pixels
// (any decoded frame when `from` is empty); empty on timeout.
core::Image WaitForChange(client::Viewer& v, uint32_t stream, const core::Image& from, int64_t min_changed,
                          int timeout_ms = 8000) {
  auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  while (std::chrono::steady_clock::now() < deadline) {
    auto f = v.Next(200);
    if (!f) return {};
    if (!*f || !(*f)->decoded || (*f)->stream_id != stream) continue;
    const core::Image& img = v.last_image(stream);
    if (from.Empty() || Diff(from, img, 30).changed > min_changed) return img;
  }
  return {};
}

// The picture of the first frame the server began to render `settle_ms` from now. Time, not a
// frame count: frames queued while the test was busy driving the phone show the old state, and
// a slow build (a sanitizer, llvmpipe) queues many and takes long over each. The server stamps
// render_start_us on the steady clock, the same as ours on one machine.
core::Image Settle(client::Viewer& v, uint32_t stream, int settle_ms = 500) {
  const auto now = std::chrono::steady_clock::now();
  const int64_t after_us =
      std::chrono::duration_cast<std::chrono::microseconds>(now.time_since_epoch()).count() + int64_t(settle_ms) * 1000;
  const auto deadline = now + std::chrono::milliseconds(settle_ms + 30000);
  while (std::chrono::steady_clock::now() < deadline) {
    auto f = v.Next(200);
    if (!f) break;
    if (*f && (*f)->decoded && (*f)->stream_id == stream && (*f)->render_start_us >= after_us) {
      return v.last_image(stream);
    }
  }
  ADD_FAILURE() << "no frame rendered " << settle_ms << " ms after the change";
  return v.last_image(stream);
}

// Param: render.backend. "gl" runs the OpenGL compute renderer (Mesa llvmpipe here).
class GaussianAvatarStream : public ::testing::TestWithParam<std::string> {};

TEST_P(GaussianAvatarStream, MouthFollowsJawOpenAndTheLeftEyeFollowsBlinkOverEveryProtocol) {
  const std::string backend = GetParam();
  fs::path dir = ScratchDir();
  fs::path model = dir / "model.npz", avatar = dir / "avatar";
  ASSERT_EQ(RunCommand(Tool() + " -q synth model --out " + model.string() + " > /dev/null"), 0);
  ASSERT_EQ(RunCommand(Tool() + " -q synth avatar --model " + model.string() + " --out " + avatar.string() +
                       " --gaussians 20000 > /dev/null"),
            0);
  std::vector<Listener> listeners = {{"facecap", FreeUdpPort()}, {"vmc", FreeUdpPort()},
                                     {"livelink", FreeUdpPort()}, {"ifacialmocap", FreeUdpPort()}};
  std::string yaml = "server:\n  bind: 127.0.0.1\n  port: " + std::to_string(FreeTcpPort()) +
                     "\n  stats_interval_s: 0\nrender:\n  width: 256\n  height: 256\n  fps: 30\n  backend: " + backend +
                     "\nencode:\n  bitrate_kbps: 4000\n"
                     "rooms:\n  - id: main\n    avatars:\n      - id: head\n        source: avatar\n"
                     "        avatar_dir: " + avatar.string() + "\n        model: " + model.string() +
                     "\ningest:\n  listeners:\n";
  for (const auto& l : listeners) {
    yaml += "    - name: " + l.protocol + "\n      protocol: " + l.protocol + "\n      address: 127.0.0.1\n      port: " +
            std::to_string(l.port) + "\n      avatar: head\n";
  }
  auto server = ServerProcess::Start(yaml, dir);
  ASSERT_TRUE(server->port() > 0) << server->Log();

  client::ViewerOptions o;
  o.port = server->port();
  auto v = client::Viewer::Connect(o);
  ASSERT_TRUE(v) << v.error().ToString();
  auto room = (*v)->Join("main", "", v1::CODEC_H264);
  ASSERT_TRUE(room) << room.error().ToString();
  uint32_t stream = room->avatars(0).streams(0).stream_id();
  ASSERT_FALSE(WaitForChange(**v, stream, {}, 0).Empty()) << "no decoded frame\n" << server->Log();
  core::Image neutral = Settle(**v, stream);

  struct Way {
    Listener listener;
    bool replay;
  };
  std::vector<Way> ways;
  if (HaveOscsend()) ways.push_back({listeners[0], false});  // liblo's oscsend, as Face Cap
  for (const auto& l : listeners) ways.push_back({l, true});  // `splatcast replay --as <protocol>`
  // llvmpipe renders a few frames per second on two shared cores: the protocols are the CPU
  // run's business, the GL run checks the backend with two of them.
  if (backend == "gl") ways.resize(2);
  for (const auto& [l, replay] : ways) {
    std::string how = l.protocol + (replay ? " (replay)" : " (oscsend)");
    ASSERT_TRUE(DriveMocap(l.protocol, l.port, {{"jawOpen", 1.0f}}, replay, dir)) << how;
    ASSERT_FALSE(WaitForChange(**v, stream, neutral, 100).Empty()) << how << ": jawOpen never changed the picture";
    DiffRegion jaw = Diff(neutral, Settle(**v, stream), 30);
    EXPECT_GT(jaw.changed, 200) << how;
    EXPECT_GT(jaw.cy, 0.55) << how << ": jawOpen changed pixels centred at y=" << jaw.cy;
    EXPECT_NEAR(jaw.cx, 0.5, 0.1) << how;
    EXPECT_GT(jaw.bottom, 10 * jaw.top) << how << ": the upper face must stay";

    ASSERT_TRUE(DriveMocap(l.protocol, l.port, {{"jawOpen", 0.0f}, {"eyeBlinkLeft", 1.0f}}, replay, dir)) << how;
    core::Image blink = Settle(**v, stream);
    DiffRegion eye = Diff(neutral, blink, 30);
    EXPECT_GT(eye.changed, 30) << how << ": eyeBlinkLeft changed nothing";
    EXPECT_LT(eye.cy, 0.5) << how << ": eyeBlinkLeft changed pixels centred at y=" << eye.cy;
    EXPECT_GT(eye.cx, 0.5) << how << ": the subject's left eye is on the image's right";
    EXPECT_GT(eye.right, 5 * eye.left) << how;
    EXPECT_GT(eye.top, 5 * eye.bottom) << how << ": the mouth must be closed again";

    ASSERT_TRUE(DriveMocap(l.protocol, l.port, {{"eyeBlinkLeft", 0.0f}}, replay, dir)) << how;
    EXPECT_LT(Diff(neutral, Settle(**v, stream), 30).changed, 30) << how << ": back to neutral";
  }
  EXPECT_NE(server->Log().find(backend == "gl" ? "renderer gl:" : "renderer cpu"), std::string::npos)
      << "rendered on the requested backend\n" << server->Log();
  EXPECT_EQ(server->Stop(), 0);
}

INSTANTIATE_TEST_SUITE_P(Backends, GaussianAvatarStream, ::testing::Values("cpu", "gl"),
                         [](const auto& param_info) { return param_info.param; });

TEST(TlsServing, HttpsAndWssWithACertificateFromTheConfig) {
  fs::path dir = ScratchDir();
  std::string python = PythonWithNumpy();  // Debian's interpreter; only its ssl module is used
  if (python.empty() || RunCommand("command -v openssl > /dev/null") != 0) GTEST_SKIP() << "needs python3 and openssl";
  ASSERT_EQ(RunCommand("openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=localhost -keyout " +
                       (dir / "key.pem").string() + " -out " + (dir / "cert.pem").string() + " > /dev/null 2>&1"),
            0);
  std::string yaml = "server:\n  bind: 127.0.0.1\n  port: " + std::to_string(FreeTcpPort()) + "\n  tls_cert: " +
                     (dir / "cert.pem").string() + "\n  tls_key: " + (dir / "key.pem").string() +
                     "\n  stats_interval_s: 0\nrender:\n  width: 64\n  height: 64\nrooms:\n  - id: main\n    avatars: [{id: a}]\n";
  auto server = ServerProcess::Start(yaml, dir);
  ASSERT_TRUE(server->port() > 0) << server->Log();
  std::string port = std::to_string(server->port());

  // HTTPS: the certificate is the one configured, /healthz answers.
  std::ofstream(dir / "probe.py") << R"(import base64, os, socket, ssl, sys
port = int(sys.argv[1])
ctx = ssl.create_default_context(cafile=sys.argv[2])
ctx.check_hostname = False
def connect():
    s = socket.create_connection(("127.0.0.1", port), timeout=5)
    return ctx.wrap_socket(s, server_hostname="localhost")
s = connect()
s.sendall(b"GET /healthz HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n")
reply = b""
while b"\r\n\r\n" not in reply or not reply.endswith(b"ok\n"):
    chunk = s.recv(4096)
    if not chunk:
        break
    reply += chunk
assert reply.startswith(b"HTTP/1.1 200"), reply[:60]
print("https ok")
# WSS: the upgrade succeeds and the first message is a binary frame (the Welcome protobuf).
s = connect()
key = base64.b64encode(os.urandom(16)).decode()
s.sendall(("GET /?room=main HTTP/1.1\r\nHost: localhost\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
           "Sec-WebSocket-Key: %s\r\nSec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: splatcast.v1\r\n\r\n" % key).encode())
data = b""
while b"\r\n\r\n" not in data:
    data += s.recv(4096)
head, rest = data.split(b"\r\n\r\n", 1)
assert head.startswith(b"HTTP/1.1 101"), head[:60]
while len(rest) < 2:
    rest += s.recv(4096)
assert rest[0] == 0x82, hex(rest[0])
print("wss ok")
)";
  std::string out = dir / "probe.out";
  int rc = RunCommand(python + " " + (dir / "probe.py").string() + " " + port + " " + (dir / "cert.pem").string() + " > " +
                      out + " 2>&1");
  std::ifstream in(out);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(rc, 0) << text << server->Log();
  EXPECT_NE(text.find("https ok"), std::string::npos) << text;
  EXPECT_NE(text.find("wss ok"), std::string::npos) << text;

  // Plain HTTP to the TLS port gets nothing useful.
  int status = -1;
  HttpGet(server->port(), "/healthz", &status);
  EXPECT_NE(status, 200);
  EXPECT_EQ(server->Stop(), 0);
}

}  // namespace
}  // namespace splatcast::test
