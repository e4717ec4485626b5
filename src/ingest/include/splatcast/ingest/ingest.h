// Mocap ingest: UDP listeners (Boost.Asio, one "ingest" thread) that decode phone mocap with
// splatcast::osc and hand the newest frame of each avatar to a LatestValue mailbox.
//
//   ingest::Options options;
//   options.listeners.push_back({.name = "facecap", .protocol = osc::Protocol::kFaceCap,
//                                .port = 9000, .avatar = "alice"});
//   auto ingest = ingest::Ingest::Start(options);           // Result<std::unique_ptr<Ingest>>
//   auto mailbox = (*ingest)->MailboxFor("alice");           // shared_ptr<LatestValue<Frame>>
//   auto frame = mailbox->WaitNewer(seen_version, 100ms);    // on the consumer's thread
//
// Routing: each datagram's sender is matched against the listener's `senders` bindings (first
// match wins; they are always allowed), else it feeds the listener's `avatar` if it is allowed
// (`allowed_senders` empty = anyone). Anything else is an unknown sender: ignored and counted.
// Bindings can be changed at run time (BindAvatar, BindSender, SetAllowedSenders).
//
// Every sender address gets its own decoder per avatar (Face Cap and VMC frames span many
// datagrams; the source port may change between datagrams, as with one oscsend per message).
//
// Floods. The route is checked first, before any rate limit: a datagram from an unknown sender
// costs one read and one pattern match, is counted (`unknown_senders`) and dropped, creates no
// decoder state, logs nothing and is charged to no bucket, so a stranger's flood never spends an
// allowed phone's budget nor pauses the socket. Routed datagrams then pass two token buckets: the
// sender's own (excess dropped unparsed) and the listener's, which bounds the decoder work of all
// routed senders together (it matters on a listener open to anyone, where a flood from many
// addresses is routed); when it is empty the listener stops reading until it refills (the kernel
// then drops). The socket is drained with recvmmsg into a large SO_RCVBUF, and the kernel's own
// drops (receive buffer full) are read from SO_RXQ_OVFL and counted in `kernel_drops`. Nothing is
// logged per datagram: rejections are counted, and warnings are rate-limited to one per listener
// every 10 s.
#pragma once

#include <splatcast/arkit/blendshapes.h>
#include <splatcast/core/latest_value.h>
#include <splatcast/core/result.h>
#include <splatcast/osc/mocap.h>

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace splatcast::ingest {

using Frame = arkit::BlendshapeFrame;
using Mailbox = core::LatestValue<arkit::BlendshapeFrame>;

// Sender patterns: "192.168.1.20", "192.168.1.20:50000", "192.168.1.0/24", "::1", "[::1]:9000",
// "fd00::/8". IPv4-mapped IPv6 senders match IPv4 patterns.
struct SenderBinding {
  std::string sender;
  std::string avatar;
};

struct ListenerOptions {
  std::string name;  // unique; used in logs, stats and rebinding
  osc::Protocol protocol = osc::Protocol::kFaceCap;
  std::string address = "0.0.0.0";           // local address to bind ("::" for IPv6)
  uint16_t port = 0;                         // 0 = ephemeral (tests), see Ingest::Port
  std::string avatar;                        // fed by allowed, unbound senders; "" = none
  std::vector<std::string> allowed_senders;  // who may feed `avatar`; empty = anyone
  std::vector<SenderBinding> senders;        // sender → avatar, always allowed
};

struct Options {
  std::vector<ListenerOptions> listeners;
  osc::DecoderOptions decoder;
  // Flood limits (token buckets, burst = a tenth of a second's worth, at least 100). A Face Cap
  // phone sends about 57 datagrams per frame, 3,400 a second at 60 Hz.
  double max_datagrams_per_sender = 20000;  // per second; excess dropped unparsed
  // Per second, of datagrams from bound or allowed senders (unknown senders are never charged);
  // excess: the socket pauses until the bucket refills.
  double max_datagrams_per_listener = 100000;
  // SO_RCVBUF asked for each socket; the kernel caps it at net.core.rmem_max, and then
  // SO_RCVBUFFORCE is tried (CAP_NET_ADMIN). 4 MiB holds about 20 ms of a 200k datagrams/s flood
  // of small datagrams. 0 = the system default (net.core.rmem_default).
  int receive_buffer_bytes = 4 << 20;
  int max_senders_per_listener = 64;  // decoder states kept; least recent evicted
  int stats_log_interval_s = 60;      // one stats line per listener; 0 = never

  // Names the first bad key: "ingest.listeners[1].port: 9000 already used by 'facecap'".
  Status Validate() const;
};

// Counters of one listener since Start. "Source" in the metrics sense.
struct ListenerStats {
  std::string name;
  osc::Protocol protocol = osc::Protocol::kFaceCap;
  uint16_t port = 0;
  std::string avatar;
  int receive_buffer_bytes = 0;  // SO_RCVBUF in effect, as getsockopt reports it
  uint64_t datagrams = 0;        // read from the socket
  uint64_t bytes = 0;
  std::array<uint64_t, osc::kNumMessageKinds> messages{};  // decoded, by osc::MessageKind
  uint64_t parse_errors = 0;     // datagrams rejected by the decoder (malformed or invalid)
  uint64_t unknown_senders = 0;  // datagrams from senders neither bound nor allowed: ignored
  uint64_t rate_limited = 0;     // datagrams dropped by the flood limits
  // Datagrams the kernel dropped before we read them (receive buffer full), from SO_RXQ_OVFL.
  // The kernel reports the count with the next datagram read, so drops at the very end of a
  // burst show once another datagram arrives.
  uint64_t kernel_drops = 0;
  uint64_t frames_committed = 0;  // frames published to a mailbox
  uint64_t frames_dropped = 0;    // published frames overwritten before anyone read them
  std::string last_error;         // the latest parse error, for diagnostics
  std::string last_refused_sender;  // address of the latest unknown sender ("" = none yet)
  int64_t last_refused_us = 0;      // steady clock, when it was refused
  std::vector<std::string> bound_avatars;  // avatars of the `senders` bindings, in their order
  struct Sender {
    std::string address;  // IP address (state is kept per address and avatar)
    std::string avatar;   // the avatar this state feeds
    uint64_t datagrams = 0;
    uint64_t frames = 0;
    int64_t last_seen_us = 0;  // steady clock
  };
  std::vector<Sender> senders;  // the senders with decoder state (bounded)
};

class Ingest {
 public:
  // Validates `options`, binds every listener (kUnavailable naming the address and port if one
  // cannot be bound) and starts the ingest thread.
  static Result<std::unique_ptr<Ingest>> Start(Options options);
  ~Ingest();  // Stop()s
  Ingest(const Ingest&) = delete;
  Ingest& operator=(const Ingest&) = delete;

  // Stops the thread and closes the sockets; mailboxes stay valid (and are Close()d, which wakes
  // their waiters). Idempotent.
  void Stop();

  // The mailbox of `avatar`, created on first use; the same one for the Ingest's lifetime.
  std::shared_ptr<Mailbox> MailboxFor(const std::string& avatar);

  // Called on the ingest thread with every frame published (recording, metrics). Keep it cheap.
  // Set it before traffic matters; it is swapped under a lock.
  using FrameObserver = std::function<void(const std::string& avatar, const Frame& frame)>;
  void SetFrameObserver(FrameObserver observer);

  // Run-time rebinding; kNotFound for an unknown listener, kInvalidArgument for a bad pattern.
  // An empty avatar removes the binding. Applies from the next datagram on.
  Status BindAvatar(const std::string& listener, const std::string& avatar);
  Status BindSender(const std::string& listener, const std::string& sender,
                    const std::string& avatar);
  Status SetAllowedSenders(const std::string& listener, const std::vector<std::string>& senders);

  // The bound port of a listener (useful with port 0).
  Result<uint16_t> Port(const std::string& listener) const;
  std::vector<ListenerStats> Stats() const;

 private:
  struct Impl;
  explicit Ingest(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// A plain UDP sender (for `splatcast replay` and tests).
class UdpSender {
 public:
  // `host` is a numeric address or a name to resolve.
  static Result<UdpSender> Open(const std::string& host, uint16_t port);
  UdpSender(UdpSender&&) noexcept;
  UdpSender& operator=(UdpSender&&) noexcept;
  ~UdpSender();
  Status Send(std::span<const std::byte> datagram);

 private:
  struct Impl;
  explicit UdpSender(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Prometheus text exposition of the counters (families splatcast_ingest_*_total, labels
// listener, protocol and, for messages, kind), for the server's /metrics.
std::string PrometheusText(const std::vector<ListenerStats>& stats);

// Parses "host:port" / "[v6]:port" for command lines.
Result<std::pair<std::string, uint16_t>> ParseHostPort(std::string_view text);

}  // namespace splatcast::ingest
