// The server's handling of client messages: a real splatcastd Daemon (synthetic avatars, port 0,
// no listeners) gets each fuzz input as one WebSocket session's messages, through the same
// transport::Handler::OnMessage the libwebsockets thread calls: protobuf parse, then
// join/subscribe/camera/blendshapes/keyframe/recording/replay/ping validation.
//
// Input: a run of messages, each [2-byte big-endian length][flags: bit 0 = binary frame][bytes].
#include <splatcast/transport/websocket_server.h>

#include <google/protobuf/stubs/logging.h>

#include <cstdlib>
#include <memory>

#include "config.h"
#include "daemon.h"
#include "fuzz_util.h"

using namespace splatcast;

namespace {

constexpr char kConfig[] = R"(
server:
  bind: 127.0.0.1
  port: 0
  static_dir: ""
  stats_interval_s: 0
  client_stats_interval_s: 0
render:
  fps: 10
  width: 32
  height: 32
  threads: 1
recording:
  enabled: false
log:
  level: off
rooms:
  - id: open
    avatars:
      - id: a1
        source: synthetic
      - id: a2
        source: synthetic
  - id: locked
    token: s3cret-room-token
    avatars:
      - id: b1
        source: synthetic
)";

transport::Handler* StartDaemon() {
  // libprotobuf logs a line per invalid UTF-8 string field; silence it so the run is not
  // spent writing stderr (the server's own handling: /work/notes/patches, docs/reliability.md).
  google::protobuf::SetLogHandler(nullptr);
  auto config = server::ParseConfig(kConfig, "fuzz-config");
  if (!config) {
    std::fprintf(stderr, "fuzz config: %s\n", config.error().message.c_str());
    std::abort();
  }
  auto daemon = server::Daemon::Start(*config, {});
  if (!daemon) {
    std::fprintf(stderr, "daemon: %s\n", daemon.error().message.c_str());
    std::abort();
  }
  // Kept for the whole run; the Daemon is a transport::Handler (DaemonImpl derives from both).
  auto* handler = dynamic_cast<transport::Handler*>(daemon->release());
  FUZZ_ASSERT(handler != nullptr);
  return handler;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static transport::Handler* handler = StartDaemon();
  static transport::SessionId next_session = 1;
  const transport::SessionId id = next_session++;
  handler->OnOpen(id, "127.0.0.1:40000");
  for (const auto& d : fuzz::SplitDatagrams(data, size)) {
    auto bytes = std::span(reinterpret_cast<const uint8_t*>(d.bytes.data()), d.bytes.size());
    // SplitDatagrams' clock byte doubles as the frame flags here.
    handler->OnMessage(id, bytes, (d.step_us / 1000) % 2 == 1);
  }
  handler->OnClose(id);
  return 0;
}
