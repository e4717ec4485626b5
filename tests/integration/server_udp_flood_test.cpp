// Issue #15 item 8, end to end: splatcastd with one Face Cap listener that allows only 127.0.0.1.
// An allowed "phone" (a socket bound to 127.0.0.1) sends Face Cap at 60 Hz for 5 s while a
// stranger (sockets bound to 127.0.0.2, which Linux loopback accepts as a source) floods the same
// port with well-formed Face Cap datagrams at about 200k/s, twice the listener's own flood limit
// (ingest::Options::max_datagrams_per_listener, 100k/s). Before the fix the stranger's datagrams
// were charged to the listener's bucket before the allowlist was checked, and the phone kept
// 50-65 % of its frames. The phone must keep >= 90 % here (all of them, when reading keeps up).
// The figures (flood rate achieved, frames sent and committed, refusals, kernel drops) are
// printed: on a loaded machine the senders may not reach 200k/s, and the output says so.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <thread>
#include <vector>

#include <splatcast/arkit/blendshapes.h>
#include <splatcast/osc/encode.h>
#include <splatcast/test/support.h>

#include "server_process.h"

namespace splatcast::test {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

constexpr int kFrameHz = 60;
constexpr int kPhoneSeconds = 5;
constexpr double kFloodTarget = 200000;  // datagrams per second, all stranger threads together
constexpr int kFloodThreads = 4;
constexpr double kListenerLimit = 100000;  // the ingest default the daemon runs with

// A UDP socket bound to a chosen loopback source address, sending to 127.0.0.1:port.
class BoundSender {
 public:
  BoundSender(const char* source, int port) : fd_(::socket(AF_INET, SOCK_DGRAM, 0)) {
    sockaddr_in local{};
    local.sin_family = AF_INET;
    ::inet_pton(AF_INET, source, &local.sin_addr);
    bound_ = fd_ >= 0 && ::bind(fd_, reinterpret_cast<sockaddr*>(&local), sizeof(local)) == 0;
    target_.sin_family = AF_INET;
    target_.sin_port = htons(uint16_t(port));
    target_.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  }
  ~BoundSender() {
    if (fd_ >= 0) ::close(fd_);
  }
  BoundSender(const BoundSender&) = delete;
  BoundSender& operator=(const BoundSender&) = delete;
  bool ok() const { return bound_; }
  bool Send(const std::vector<std::byte>& d) {
    return ::sendto(fd_, d.data(), d.size(), 0, reinterpret_cast<const sockaddr*>(&target_),
                    sizeof(target_)) == ssize_t(d.size());
  }
  // `count` (<= 64) copies of `d` in one sendmmsg; how many the kernel took.
  int SendCopies(const std::vector<std::byte>& d, int count) {
    iovec iov[64];
    mmsghdr msgs[64] = {};
    count = std::min(count, 64);
    for (int i = 0; i < count; ++i) {
      iov[i] = {const_cast<std::byte*>(d.data()), d.size()};
      msgs[i].msg_hdr.msg_name = &target_;
      msgs[i].msg_hdr.msg_namelen = sizeof(target_);
      msgs[i].msg_hdr.msg_iov = &iov[i];
      msgs[i].msg_hdr.msg_iovlen = 1;
    }
    const int n = ::sendmmsg(fd_, msgs, unsigned(count), 0);
    return n < 0 ? 0 : n;
  }

 private:
  int fd_;
  bool bound_ = false;
  sockaddr_in target_{};
};

arkit::BlendshapeFrame PhoneFrame(int i) {
  arkit::BlendshapeFrame f;
  for (int k = 0; k < arkit::kNumBlendshapes; ++k) f.weights[k] = float((k * 7 + i * 13) % 101) / 100.0f;
  f.head_rotation = {0.01f * float(i % 50), -0.02f, 0.03f};
  f.has_head_rotation = true;
  f.timestamp_s = double(i) / kFrameHz;
  return f;
}

struct Counters {
  double frames = -1, unknown = -1, rate_limited = -1, datagrams = -1, kernel_drops = -1;
};

Counters Read(int http_port) {
  const std::string m = HttpGet(http_port, "/metrics");
  const std::string lab = "listener=\"phone\",protocol=\"facecap\"";
  Counters c;
  c.frames = MetricValue(m, "splatcast_ingest_frames_total{" + lab + "}");
  c.unknown = MetricValue(m, "splatcast_ingest_errors_total{" + lab + ",reason=\"unknown_sender\"}");
  c.rate_limited = MetricValue(m, "splatcast_ingest_errors_total{" + lab + ",reason=\"rate_limited\"}");
  c.datagrams = MetricValue(m, "splatcast_ingest_datagrams_total{" + lab + "}");
  c.kernel_drops = MetricValue(m, "splatcast_ingest_kernel_drops_total{" + lab + "}");  // -1: not exported
  return c;
}

TEST(ServerUdpFlood, StrangerFloodLeavesTheAllowedPhoneItsFrames) {
  const auto dir = ScratchDir();
  const int udp_port = FreeUdpPort();
  const std::string yaml = "server:\n  bind: 127.0.0.1\n  port: " + std::to_string(FreeTcpPort()) +
                           "\n  stats_interval_s: 0\n"
                           "render:\n  width: 64\n  height: 64\n  fps: 10\n"
                           "rooms:\n  - id: main\n    avatars:\n      - id: phone_avatar\n"
                           "ingest:\n  listeners:\n    - name: phone\n      protocol: facecap\n"
                           "      address: 127.0.0.1\n      port: " +
                           std::to_string(udp_port) +
                           "\n      avatar: phone_avatar\n      allowed_senders: [\"127.0.0.1\"]\n";
  auto server = ServerProcess::Start(yaml, dir);
  ASSERT_TRUE(server && server->port() > 0) << "splatcastd did not start:\n" << (server ? server->Log() : "");

  BoundSender phone("127.0.0.1", udp_port);
  ASSERT_TRUE(phone.ok());
  std::vector<std::unique_ptr<BoundSender>> strangers;
  for (int i = 0; i < kFloodThreads; ++i) {
    strangers.push_back(std::make_unique<BoundSender>("127.0.0.2", udp_port));
    ASSERT_TRUE(strangers.back()->ok()) << "cannot bind 127.0.0.2 on loopback";
  }
  // Well-formed Face Cap: the /W 51 (tongueOut) datagram, which commits a frame when routed.
  const auto flood_datagram = osc::EncodeFaceCap(PhoneFrame(0))->back();

  const Counters before = Read(server->port());
  ASSERT_GE(before.frames, 0) << "no splatcast_ingest_frames_total for listener phone";
  ASSERT_GE(before.unknown, 0);

  // The stranger: kFloodThreads threads, each paced to its share in sendmmsg batches of 64.
  std::atomic<bool> stop{false};
  std::vector<std::atomic<int64_t>> sent(kFloodThreads);
  std::vector<std::thread> flood;
  const auto flood_start = Clock::now();
  for (int t = 0; t < kFloodThreads; ++t) {
    flood.emplace_back([&, t] {
      constexpr int kBatch = 64;
      const auto period = std::chrono::duration<double>(kBatch / (kFloodTarget / kFloodThreads));
      auto next = Clock::now();
      while (!stop.load(std::memory_order_relaxed)) {
        sent[size_t(t)].fetch_add(strangers[size_t(t)]->SendCopies(flood_datagram, kBatch),
                                  std::memory_order_relaxed);
        next += std::chrono::duration_cast<Clock::duration>(period);
        const auto now = Clock::now();
        if (next > now) {
          std::this_thread::sleep_until(next);
        } else if (now - next > 50ms) {
          next = now;  // behind: do not burst to catch up
        }
      }
    });
  }
  std::this_thread::sleep_for(200ms);  // the flood is in full swing before the phone starts
  const double flood_sent_before_phone = [&] {
    int64_t n = 0;
    for (auto& s : sent) n += s.load();
    return double(n);
  }();

  // The phone: 300 frames at 60 Hz, each frame's datagrams back to back as the Face Cap app does.
  const int frames = kFrameHz * kPhoneSeconds;
  int phone_datagrams = 0, phone_send_failures = 0;
  const auto phone_start = Clock::now();
  for (int i = 0; i < frames; ++i) {
    const auto datagrams = osc::EncodeFaceCap(PhoneFrame(i));
    ASSERT_TRUE(datagrams.has_value());
    for (const auto& d : *datagrams) {
      if (phone.Send(d)) {
        ++phone_datagrams;
      } else {
        ++phone_send_failures;
      }
    }
    std::this_thread::sleep_until(phone_start + (i + 1) * std::chrono::microseconds(1000000 / kFrameHz));
  }
  const double phone_seconds = std::chrono::duration<double>(Clock::now() - phone_start).count();
  const double flood_sent_during_phone = [&] {
    int64_t n = 0;
    for (auto& s : sent) n += s.load();
    return double(n) - flood_sent_before_phone;
  }();
  stop = true;
  for (auto& t : flood) t.join();
  const double flood_seconds = std::chrono::duration<double>(Clock::now() - flood_start).count();
  double flood_total = 0;
  for (auto& s : sent) flood_total += double(s.load());

  // Let the daemon drain its socket (4 MiB of receive buffer at most), then read the counters.
  Counters after = Read(server->port());
  for (int i = 0; i < 40; ++i) {
    std::this_thread::sleep_for(50ms);
    const Counters again = Read(server->port());
    const bool settled = again.frames == after.frames && again.datagrams == after.datagrams;
    after = again;
    if (settled && after.frames - before.frames >= frames) break;
  }

  const double committed = after.frames - before.frames;
  const double refused = after.unknown - before.unknown;
  const double flood_rate = flood_total / flood_seconds;
  const double flood_rate_with_phone = flood_sent_during_phone / phone_seconds;
  std::printf(
      "flood: %.0f datagrams in %.2f s from %d threads on 127.0.0.2 = %.0f/s (%.0f/s while the phone sent; "
      "target %.0f/s, listener limit %.0f/s)\n"
      "phone: %d frames (%d datagrams, %d send failures) at %d Hz in %.2f s; committed %.0f = %.1f %%\n"
      "daemon: unknown-sender refusals +%.0f (%.1f %% of the flood), rate-limited +%.0f, datagrams read +%.0f, "
      "kernel drops %s\n",
      flood_total, flood_seconds, kFloodThreads, flood_rate, flood_rate_with_phone, kFloodTarget, kListenerLimit,
      frames, phone_datagrams, phone_send_failures, kFrameHz, phone_seconds, committed, 100.0 * committed / frames,
      refused, 100.0 * refused / flood_total, after.rate_limited - before.rate_limited, after.datagrams - before.datagrams,
      after.kernel_drops < 0 ? "not exported"
                             : std::to_string(int64_t(after.kernel_drops - before.kernel_drops)).c_str());
  if (flood_rate_with_phone < kListenerLimit) {
    std::printf("note: the flood stayed under the listener's limit (%.0f/s) on this machine, below the regime of "
                "issue #15 item 8\n",
                kListenerLimit);
  }

  EXPECT_GE(committed, 0.9 * frames) << server->Log();
  EXPECT_LE(committed, double(frames));
  EXPECT_GT(refused, 0) << "the stranger's datagrams are read, refused and counted";
  EXPECT_EQ(after.rate_limited - before.rate_limited, 0) << "a stranger is never charged to a bucket";
  EXPECT_EQ(server->Stop(), 0) << "SIGTERM must give a clean exit";
}

}  // namespace
}  // namespace splatcast::test
