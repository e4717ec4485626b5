// <utility> must come before Boost 1.74 Asio with g++ 12 in C++20 (build-notes.md).
#include <netinet/in.h>
#include <pthread.h>
#include <splatcast/core/log.h>
#include <splatcast/core/token_bucket.h>
#include <splatcast/ingest/ingest.h>
#include <sys/socket.h>

#include <algorithm>
#include <boost/asio.hpp>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <map>
#include <mutex>
#include <set>
#include <thread>
#include <utility>

namespace splatcast::ingest {
namespace {

namespace asio = boost::asio;
using udp = asio::ip::udp;
using boost::system::error_code;

constexpr size_t kMaxDatagram = 65536;
// recvmmsg reads up to kRecvBatch datagrams per call, and a wake-up makes at most
// kRecvCallsPerWake calls before yielding to timers and the other sockets (then resumes at once).
constexpr int kRecvBatch = 32;
constexpr int kRecvCallsPerWake = 8;
constexpr int64_t kWarnIntervalUs = 10'000'000;

int64_t NowUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

asio::ip::address Normalize(const asio::ip::address& a) {
  if (a.is_v6() && a.to_v6().is_v4_mapped()) {
    return asio::ip::make_address_v4(asio::ip::v4_mapped, a.to_v6());
  }
  return a;
}

// The sender of a datagram read with recvmmsg; false for an address family we do not serve.
bool ToEndpoint(const sockaddr_storage& from, socklen_t length, udp::endpoint* out) {
  if (from.ss_family == AF_INET && length >= socklen_t(sizeof(sockaddr_in))) {
    sockaddr_in in{};
    std::memcpy(&in, &from, sizeof(in));
    *out = udp::endpoint(asio::ip::address_v4(ntohl(in.sin_addr.s_addr)), ntohs(in.sin_port));
    return true;
  }
  if (from.ss_family == AF_INET6 && length >= socklen_t(sizeof(sockaddr_in6))) {
    sockaddr_in6 in6{};
    std::memcpy(&in6, &from, sizeof(in6));
    asio::ip::address_v6::bytes_type bytes;
    std::memcpy(bytes.data(), &in6.sin6_addr, bytes.size());
    *out = udp::endpoint(Normalize(asio::ip::address_v6(bytes, in6.sin6_scope_id)),
                         ntohs(in6.sin6_port));
    return true;
  }
  return false;
}

std::string Format(const udp::endpoint& ep) {
  const auto a = Normalize(ep.address());
  return a.is_v6() ? "[" + a.to_string() + "]:" + std::to_string(ep.port())
                   : a.to_string() + ":" + std::to_string(ep.port());
}

struct Pattern {
  asio::ip::address address;
  int prefix = -1;    // -1: the whole address
  uint16_t port = 0;  // 0: any port
};

Result<uint16_t> ParsePort(std::string_view text, std::string_view whole) {
  uint32_t port = 0;
  if (text.empty() || text.size() > 5) {
    return MakeError(ErrorCode::kInvalidArgument, "bad port in '" + std::string(whole) + "'");
  }
  for (char c : text) {
    if (c < '0' || c > '9') {
      return MakeError(ErrorCode::kInvalidArgument, "bad port in '" + std::string(whole) + "'");
    }
    port = port * 10 + uint32_t(c - '0');
  }
  if (port == 0 || port > 65535) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "port out of range 1..65535 in '" + std::string(whole) + "'");
  }
  return uint16_t(port);
}

Result<Pattern> ParsePattern(std::string_view text) {
  Pattern p;
  std::string_view host = text;
  if (!text.empty() && text.front() == '[') {
    const size_t close = text.find(']');
    if (close == std::string_view::npos) {
      return MakeError(ErrorCode::kInvalidArgument,
                       "sender '" + std::string(text) + "': missing ']'");
    }
    host = text.substr(1, close - 1);
    std::string_view rest = text.substr(close + 1);
    if (!rest.empty()) {
      if (rest.front() != ':') {
        return MakeError(ErrorCode::kInvalidArgument,
                         "sender '" + std::string(text) + "': expected ':port' after ']'");
      }
      SPLATCAST_ASSIGN_OR_RETURN(p.port, ParsePort(rest.substr(1), text));
    }
  } else if (const size_t slash = text.find('/'); slash != std::string_view::npos) {
    host = text.substr(0, slash);
    const std::string_view bits = text.substr(slash + 1);
    int prefix = 0;
    if (bits.empty() || bits.size() > 3) {
      return MakeError(ErrorCode::kInvalidArgument,
                       "sender '" + std::string(text) + "': bad prefix length");
    }
    for (char c : bits) {
      if (c < '0' || c > '9') {
        return MakeError(ErrorCode::kInvalidArgument,
                         "sender '" + std::string(text) + "': bad prefix length");
      }
      prefix = prefix * 10 + (c - '0');
    }
    p.prefix = prefix;
  } else if (std::count(text.begin(), text.end(), ':') == 1) {
    const size_t colon = text.find(':');
    host = text.substr(0, colon);
    SPLATCAST_ASSIGN_OR_RETURN(p.port, ParsePort(text.substr(colon + 1), text));
  }
  error_code ec;
  p.address = Normalize(asio::ip::make_address(std::string(host), ec));
  if (ec) {
    return MakeError(ErrorCode::kInvalidArgument, "sender '" + std::string(text) + "': '" +
                                                      std::string(host) + "' is not an IP address");
  }
  const int bits = p.address.is_v4() ? 32 : 128;
  if (p.prefix > bits) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "sender '" + std::string(text) + "': prefix longer than the address");
  }
  return p;
}

bool Matches(const Pattern& p, const udp::endpoint& ep) {
  const auto a = Normalize(ep.address());
  if (p.port != 0 && p.port != ep.port()) return false;
  if (a.is_v4() != p.address.is_v4()) return false;
  if (p.prefix < 0) return a == p.address;
  auto prefix_equal = [&](const auto& x, const auto& y) {
    int bits = p.prefix;
    for (size_t i = 0; i < x.size() && bits > 0; ++i, bits -= 8) {
      const unsigned mask = bits >= 8 ? 0xffu : (0xffu << (8 - bits)) & 0xffu;
      if ((x[i] & mask) != (y[i] & mask)) return false;
    }
    return true;
  };
  if (a.is_v4()) return prefix_equal(a.to_v4().to_bytes(), p.address.to_v4().to_bytes());
  return prefix_equal(a.to_v6().to_bytes(), p.address.to_v6().to_bytes());
}

Result<std::vector<Pattern>> ParsePatterns(const std::vector<std::string>& texts) {
  std::vector<Pattern> out;
  for (const std::string& t : texts) {
    SPLATCAST_ASSIGN_OR_RETURN(Pattern p, ParsePattern(t));
    out.push_back(p);
  }
  return out;
}

// The flood limits: a burst of a tenth of a second's worth, at least 100 datagrams.
core::TokenBucket FloodBucket(double per_s) { return {per_s, std::max(100.0, per_s / 10.0)}; }

struct SenderState {
  std::unique_ptr<osc::Decoder> decoder;
  core::TokenBucket bucket;
  uint64_t datagrams = 0;
  uint64_t frames = 0;
  int64_t last_seen_us = 0;
};

using SenderKey = std::pair<asio::ip::address, std::string>;

struct Delivery {
  std::string avatar;
  Frame frame;
};

// What recvmmsg fills for one datagram besides its bytes.
struct RecvSlot {
  sockaddr_storage from{};
  alignas(cmsghdr) std::array<char, CMSG_SPACE(sizeof(uint32_t)) + 64> control{};  // SO_RXQ_OVFL
};

struct Listener {
  Listener(asio::io_context& io, ListenerOptions o)
      : options(std::move(o)),
        socket(io),
        poll_timer(io),
        resume_timer(io),
        // Not zeroed: the kernel writes each slot, and a small datagram touches only one page.
        buffers(new std::byte[kRecvBatch * kMaxDatagram]) {}

  // Guarded by mutex: options' routing fields, patterns, senders, stats.
  mutable std::mutex mutex;
  ListenerOptions options;
  std::vector<Pattern> allowed;
  std::vector<std::pair<Pattern, std::string>> bindings;
  // Decoder state per sender address and avatar: a phone keeps one stream even if its source
  // port changes (app restart, one process per message like oscsend), while two senders on one
  // address bound to different avatars stay apart.
  std::map<SenderKey, SenderState> senders;
  ListenerStats stats;
  core::TokenBucket bucket;  // charged by routed datagrams only
  int64_t last_warn_us = 0;
  uint64_t errors_since_warn = 0;
  uint64_t datagrams_at_last_log = 0;
  uint32_t last_drop_count = 0;  // the kernel's cumulative SO_RXQ_OVFL count, as last seen
  // The latest unknown sender (a phone the allowlist refuses, or one sending to the wrong
  // listener): kept as an address, turned into text only when Stats() is read.
  asio::ip::address last_refused;
  int64_t last_refused_us = 0;

  // Touched only on the ingest thread.
  uint16_t port = 0;
  udp::socket socket;
  asio::steady_timer poll_timer;
  asio::steady_timer resume_timer;
  bool poll_armed = false;
  std::unique_ptr<std::byte[]> buffers;  // kRecvBatch slots of kMaxDatagram bytes
  std::array<RecvSlot, kRecvBatch> slots;
  std::array<iovec, kRecvBatch> iovs{};
  std::array<mmsghdr, kRecvBatch> msgs{};
  std::vector<Frame> scratch;
  int64_t last_read_error_warn_us = 0;

  std::span<const std::byte> Datagram(int i) const {
    return {buffers.get() + size_t(i) * kMaxDatagram, msgs[size_t(i)].msg_len};
  }

  // Resets the recvmmsg headers (the kernel overwrites lengths and flags).
  void PrepareBatch() {
    for (size_t i = 0; i < size_t(kRecvBatch); ++i) {
      iovs[i] = {buffers.get() + i * kMaxDatagram, kMaxDatagram};
      msghdr& h = msgs[i].msg_hdr;
      h = {};
      h.msg_name = &slots[i].from;
      h.msg_namelen = sizeof(slots[i].from);
      h.msg_iov = &iovs[i];
      h.msg_iovlen = 1;
      h.msg_control = slots[i].control.data();
      h.msg_controllen = slots[i].control.size();
      msgs[i].msg_len = 0;
    }
  }

  // Caller holds mutex. SO_RXQ_OVFL rides along whenever the socket has dropped anything: the
  // cumulative count (uint32, wraps) at the time the datagram was queued.
  void CountKernelDrops(msghdr& h) {
    for (cmsghdr* c = CMSG_FIRSTHDR(&h); c != nullptr; c = CMSG_NXTHDR(&h, c)) {
      if (c->cmsg_level != SOL_SOCKET || c->cmsg_type != SO_RXQ_OVFL) continue;
      if (c->cmsg_len < CMSG_LEN(sizeof(uint32_t))) continue;
      uint32_t count = 0;
      std::memcpy(&count, CMSG_DATA(c), sizeof(count));
      stats.kernel_drops += uint32_t(count - last_drop_count);
      last_drop_count = count;
    }
  }

  // Caller holds mutex. The avatar this sender feeds, or nullptr for an unknown sender.
  const std::string* Route(const udp::endpoint& ep) const {
    for (const auto& [pattern, avatar] : bindings) {
      if (Matches(pattern, ep)) return &avatar;
    }
    if (options.avatar.empty()) return nullptr;
    if (allowed.empty()) return &options.avatar;
    for (const Pattern& p : allowed) {
      if (Matches(p, ep)) return &options.avatar;
    }
    return nullptr;
  }
};

// Asks for `bytes` of receive buffer (SO_RCVBUF, capped by net.core.rmem_max; then
// SO_RCVBUFFORCE, which CAP_NET_ADMIN may use past the cap). Best effort: returns what is in
// effect, as getsockopt reports it.
int SetReceiveBuffer(int fd, int bytes) {
  int actual = 0;
  socklen_t length = sizeof(actual);
  if (bytes > 0) {
    ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &bytes, sizeof(bytes));
    ::getsockopt(fd, SOL_SOCKET, SO_RCVBUF, &actual, &length);
    if (actual < bytes) ::setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &bytes, sizeof(bytes));
  }
  length = sizeof(actual);
  ::getsockopt(fd, SOL_SOCKET, SO_RCVBUF, &actual, &length);
  return actual;
}

}  // namespace

struct Ingest::Impl {
  explicit Impl(Options o) : options(std::move(o)), stats_timer(io) {}

  Options options;
  asio::io_context io;
  std::vector<std::unique_ptr<Listener>> listeners;
  asio::steady_timer stats_timer;
  std::thread thread;
  bool stopped = false;

  std::mutex mailbox_mutex;
  std::map<std::string, std::shared_ptr<Mailbox>> mailboxes;
  std::mutex observer_mutex;
  FrameObserver observer;

  Listener* Find(const std::string& name) const {
    for (const auto& l : listeners) {
      if (l->options.name == name) return l.get();
    }
    return nullptr;
  }

  std::shared_ptr<Mailbox> MailboxFor(const std::string& avatar) {
    std::lock_guard lock(mailbox_mutex);
    auto& slot = mailboxes[avatar];
    if (!slot) slot = std::make_shared<Mailbox>();
    return slot;
  }

  void Deliver(Listener& l, std::vector<Delivery>& deliveries) {
    if (deliveries.empty()) return;
    {
      // Counted before publishing, so a consumer that sees a frame also sees it counted.
      std::lock_guard lock(l.mutex);
      l.stats.frames_committed += deliveries.size();
    }
    uint64_t dropped = 0;
    for (const Delivery& d : deliveries) {
      if (MailboxFor(d.avatar)->Publish(d.frame)) ++dropped;
    }
    {
      std::lock_guard lock(observer_mutex);
      if (observer) {
        for (const Delivery& d : deliveries) observer(d.avatar, d.frame);
      }
    }
    if (dropped > 0) {
      std::lock_guard lock(l.mutex);
      l.stats.frames_dropped += dropped;
    }
    deliveries.clear();
  }

  // Caller holds l.mutex.
  SenderState& AddSender(Listener& l, const SenderKey& key) {
    if (int(l.senders.size()) >= options.max_senders_per_listener) {
      auto oldest = std::min_element(l.senders.begin(), l.senders.end(), [](auto& a, auto& b) {
        return a.second.last_seen_us < b.second.last_seen_us;
      });
      l.senders.erase(oldest);
    }
    SenderState s;
    s.decoder = osc::CreateDecoder(l.options.protocol, options.decoder);
    s.bucket = FloodBucket(options.max_datagrams_per_sender);
    return l.senders.emplace(key, std::move(s)).first->second;
  }

  // Caller holds l.mutex. The route comes first and costs unknown senders nothing else: no
  // bucket is charged, no state is created, nothing is logged. Returns false when the listener's
  // bucket is empty (the caller pauses reading); only routed datagrams can empty it.
  bool OnDatagram(Listener& l, const udp::endpoint& ep, std::span<const std::byte> datagram,
                  int64_t now, std::vector<Delivery>& out) {
    const std::string* route = l.Route(ep);
    if (route == nullptr) {
      ++l.stats.unknown_senders;
      l.last_refused = ep.address();
      l.last_refused_us = now;
      return true;
    }
    const SenderKey key(ep.address(), *route);
    auto it = l.senders.find(key);
    bool charged = false;
    SenderState* state = nullptr;
    if (it != l.senders.end()) {
      state = &it->second;
    } else {
      // A new decoder state is decoder work: a flood from many (spoofed) addresses on a listener
      // open to anyone is bounded by the listener's bucket before it creates any state.
      if (!l.bucket.Take(now)) {
        ++l.stats.rate_limited;
        return false;
      }
      charged = true;
      state = &AddSender(l, key);
    }
    SenderState& s = *state;
    ++s.datagrams;
    s.last_seen_us = now;
    if (!s.bucket.Take(now)) {  // this sender's excess never reaches the listener's bucket
      ++l.stats.rate_limited;
      return true;
    }
    if (!charged && !l.bucket.Take(now)) {
      ++l.stats.rate_limited;
      return false;
    }
    const auto before = s.decoder->counters().messages;
    l.scratch.clear();
    const Status st = s.decoder->Feed(datagram, now, l.scratch);
    const auto& after = s.decoder->counters().messages;
    for (int k = 0; k < osc::kNumMessageKinds; ++k) l.stats.messages[k] += after[k] - before[k];
    if (!st) {
      ++l.stats.parse_errors;
      l.stats.last_error = Format(ep) + ": " + st.error().ToString();
      ++l.errors_since_warn;
      if (now - l.last_warn_us >= kWarnIntervalUs) {
        SPLATCAST_LOG_WARN("ingest", "{}: rejected {} datagram(s), latest: {}", l.options.name,
                           l.errors_since_warn, l.stats.last_error);
        l.last_warn_us = now;
        l.errors_since_warn = 0;
      }
    }
    s.frames += l.scratch.size();
    for (Frame& f : l.scratch) out.push_back({*route, std::move(f)});
    return true;
  }

  // The `n` datagrams of the last recvmmsg, under one lock. False: the listener's bucket is empty.
  bool OnBatch(Listener& l, int n, std::vector<Delivery>& out) {
    const int64_t now = NowUs();
    std::lock_guard lock(l.mutex);
    bool keep_reading = true;
    for (int i = 0; i < n; ++i) {
      mmsghdr& m = l.msgs[size_t(i)];
      l.CountKernelDrops(m.msg_hdr);
      ++l.stats.datagrams;
      l.stats.bytes += m.msg_len;
      udp::endpoint ep;
      if (!ToEndpoint(l.slots[size_t(i)].from, m.msg_hdr.msg_namelen, &ep)) {
        ++l.stats.unknown_senders;
        continue;
      }
      // The rest of a batch is still routed and counted after the bucket runs dry.
      keep_reading = OnDatagram(l, ep, l.Datagram(i), now, out) && keep_reading;
    }
    return keep_reading;
  }

  // Drains the socket: recvmmsg until it would block, then waits for readiness with Asio's
  // reactor (edge-triggered, hence the drain). After kRecvCallsPerWake full batches it yields
  // (post) so timers and other listeners run; when the listener's bucket is empty it pauses.
  void ReadSome(Listener& l) {
    if (!l.socket.is_open()) return;
    enum class Next { kWait, kYield, kPause, kRetry } next = Next::kYield;
    std::vector<Delivery> deliveries;
    for (int call = 0; call < kRecvCallsPerWake; ++call) {
      l.PrepareBatch();
      const int n =
          ::recvmmsg(l.socket.native_handle(), l.msgs.data(), kRecvBatch, MSG_DONTWAIT, nullptr);
      if (n < 0) {
        const int err = errno;
        if (err == EINTR) continue;
        if (err == EAGAIN || err == EWOULDBLOCK) {
          next = Next::kWait;
          break;
        }
        // ECONNREFUSED and friends (ICMP) are transient; anything else is retried after a pause,
        // never spun on.
        const int64_t now = NowUs();
        if (now - l.last_read_error_warn_us >= kWarnIntervalUs) {
          SPLATCAST_LOG_WARN("ingest", "{}: recvmmsg failed: {}", l.options.name,
                             std::strerror(err));
          l.last_read_error_warn_us = now;
        }
        next = Next::kRetry;
        break;
      }
      if (!OnBatch(l, n, deliveries)) {
        next = Next::kPause;
        break;
      }
      if (n < kRecvBatch) {  // it would block now
        next = Next::kWait;
        break;
      }
    }
    Deliver(l, deliveries);
    ArmPoll(l);
    switch (next) {
      case Next::kWait:
        l.socket.async_wait(udp::socket::wait_read, [this, &l](const error_code& ec) {
          if (ec == asio::error::operation_aborted || !l.socket.is_open()) return;
          if (ec) return PauseReading(l, 10'000);
          ReadSome(l);
        });
        return;
      case Next::kYield:
        asio::post(io, [this, &l] { ReadSome(l); });
        return;
      case Next::kPause: {
        int64_t wait_us = 0;
        {
          std::lock_guard lock(l.mutex);
          wait_us = std::max<int64_t>(1000, l.bucket.WaitUs(NowUs()));
        }
        return PauseReading(l, wait_us);
      }
      case Next::kRetry:
        return PauseReading(l, 10'000);
    }
  }

  void PauseReading(Listener& l, int64_t wait_us) {
    l.resume_timer.expires_after(std::chrono::microseconds(wait_us));
    l.resume_timer.async_wait([this, &l](const error_code& ec) {
      if (!ec) ReadSome(l);
    });
  }

  void ArmPoll(Listener& l) {
    if (l.poll_armed) return;
    bool pending = false;
    {
      std::lock_guard lock(l.mutex);
      for (const auto& [ep, s] : l.senders) pending = pending || s.decoder->HasPending();
    }
    if (!pending) return;
    l.poll_armed = true;
    l.poll_timer.expires_after(std::chrono::microseconds(options.decoder.commit_timeout_us));
    l.poll_timer.async_wait([this, &l](const error_code& ec) {
      l.poll_armed = false;
      if (ec) return;
      std::vector<Delivery> deliveries;
      {
        std::lock_guard lock(l.mutex);
        const int64_t now = NowUs();
        for (auto& [key, s] : l.senders) {
          if (auto f = s.decoder->Poll(now)) {
            ++s.frames;
            deliveries.push_back({key.second, *f});
          }
        }
      }
      Deliver(l, deliveries);
      ArmPoll(l);
    });
  }

  void ScheduleStatsLog() {
    if (options.stats_log_interval_s <= 0) return;
    stats_timer.expires_after(std::chrono::seconds(options.stats_log_interval_s));
    stats_timer.async_wait([this](const error_code& ec) {
      if (ec) return;
      for (const auto& l : listeners) {
        std::lock_guard lock(l->mutex);
        const ListenerStats& s = l->stats;
        if (s.datagrams == l->datagrams_at_last_log) continue;
        l->datagrams_at_last_log = s.datagrams;
        SPLATCAST_LOG_INFO("ingest",
                           "{} ({} :{}): {} datagrams, {} frames ({} dropped), {} parse errors, "
                           "{} unknown senders, {} rate-limited",
                           l->options.name, osc::ToString(l->options.protocol), l->port,
                           s.datagrams, s.frames_committed, s.frames_dropped, s.parse_errors,
                           s.unknown_senders, s.rate_limited);
      }
      ScheduleStatsLog();
    });
  }
};

Status Options::Validate() const {
  auto bad = [](const std::string& key, const std::string& what) {
    return MakeError(ErrorCode::kInvalidArgument, "ingest." + key + ": " + what);
  };
  std::set<std::string> names;
  std::map<std::pair<std::string, uint16_t>, std::string> ports;
  for (size_t i = 0; i < listeners.size(); ++i) {
    const ListenerOptions& l = listeners[i];
    const std::string key = "listeners[" + std::to_string(i) + "]";
    if (l.name.empty()) return bad(key + ".name", "must not be empty");
    if (names.count(l.name)) return bad(key + ".name", "'" + l.name + "' used twice");
    names.insert(l.name);
    error_code ec;
    asio::ip::make_address(l.address, ec);
    if (ec) return bad(key + ".address", "'" + l.address + "' is not an IP address");
    if (l.port != 0) {
      auto [it, inserted] = ports.emplace(std::make_pair(l.address, l.port), l.name);
      if (!inserted) {
        return bad(key + ".port", std::to_string(l.port) + " already used by '" + it->second + "'");
      }
    }
    for (size_t j = 0; j < l.allowed_senders.size(); ++j) {
      if (auto p = ParsePattern(l.allowed_senders[j]); !p) {
        return bad(key + ".allowed_senders[" + std::to_string(j) + "]", p.error().message);
      }
    }
    for (size_t j = 0; j < l.senders.size(); ++j) {
      const std::string skey = key + ".senders[" + std::to_string(j) + "]";
      if (auto p = ParsePattern(l.senders[j].sender); !p) return bad(skey, p.error().message);
      if (l.senders[j].avatar.empty()) return bad(skey + ".avatar", "must not be empty");
    }
  }
  if (!(max_datagrams_per_sender > 0)) return bad("max_datagrams_per_sender", "must be > 0");
  if (!(max_datagrams_per_listener > 0)) return bad("max_datagrams_per_listener", "must be > 0");
  if (max_senders_per_listener < 1) return bad("max_senders_per_listener", "must be >= 1");
  if (receive_buffer_bytes < 0) return bad("receive_buffer_bytes", "must be >= 0 (0 = as is)");
  if (stats_log_interval_s < 0) return bad("stats_log_interval_s", "must be >= 0");
  if (decoder.commit_timeout_us <= 0) return bad("decoder.commit_timeout_us", "must be > 0");
  if (decoder.vmc_timer_commit_us <= 0) return bad("decoder.vmc_timer_commit_us", "must be > 0");
  if (decoder.facecap_translation_scale < 0) {
    return bad("decoder.facecap_translation_scale", "must be >= 0 (0 = guess)");
  }
  if (decoder.osc_limits.max_bundle_depth < 1) {
    return bad("decoder.osc_limits.max_bundle_depth", "must be >= 1");
  }
  return Ok();
}

Ingest::Ingest(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Ingest::~Ingest() { Stop(); }

Result<std::unique_ptr<Ingest>> Ingest::Start(Options options) {
  SPLATCAST_RETURN_IF_ERROR(options.Validate());
  auto impl = std::make_unique<Impl>(std::move(options));
  for (const ListenerOptions& lo : impl->options.listeners) {
    auto l = std::make_unique<Listener>(impl->io, lo);
    l->allowed = *ParsePatterns(lo.allowed_senders);
    for (const SenderBinding& b : lo.senders)
      l->bindings.emplace_back(*ParsePattern(b.sender), b.avatar);
    l->bucket = FloodBucket(impl->options.max_datagrams_per_listener);
    l->stats.name = lo.name;
    l->stats.protocol = lo.protocol;
    error_code ec;
    const udp::endpoint local(asio::ip::make_address(lo.address, ec), lo.port);
    const std::string where = "ingest: listener '" + lo.name + "': udp " + lo.address + ":" +
                              std::to_string(lo.port) + ": ";
    l->socket.open(local.protocol(), ec);
    if (ec) return MakeError(ErrorCode::kUnavailable, where + "cannot open: " + ec.message());
    l->socket.bind(local, ec);
    if (ec) return MakeError(ErrorCode::kUnavailable, where + "cannot bind: " + ec.message());
    l->stats.receive_buffer_bytes =
        SetReceiveBuffer(l->socket.native_handle(), impl->options.receive_buffer_bytes);
    if (const int one = 1;
        ::setsockopt(l->socket.native_handle(), SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof(one)) != 0) {
      SPLATCAST_LOG_WARN("ingest", "{}: SO_RXQ_OVFL unavailable ({}): kernel drops not counted",
                         lo.name, std::strerror(errno));
    }
    l->socket.non_blocking(true, ec);
    if (ec) return MakeError(ErrorCode::kUnavailable, where + ec.message());
    l->port = l->socket.local_endpoint(ec).port();
    l->stats.port = l->port;
    impl->listeners.push_back(std::move(l));
  }
  for (const auto& l : impl->listeners) {
    Listener* raw_listener = l.get();
    asio::post(impl->io, [impl = impl.get(), raw_listener] { impl->ReadSome(*raw_listener); });
    SPLATCAST_LOG_INFO("ingest",
                       "listening for {} on udp {}:{} (avatar '{}', {} sender bindings, {} allowed "
                       "senders, SO_RCVBUF {} bytes)",
                       osc::ToString(l->options.protocol), l->options.address, l->port,
                       l->options.avatar, l->bindings.size(), l->allowed.size(),
                       l->stats.receive_buffer_bytes);
  }
  impl->ScheduleStatsLog();
  Impl* raw = impl.get();
  try {
    impl->thread = std::thread([raw] {
      pthread_setname_np(pthread_self(), "ingest");
      raw->io.run();
    });
  } catch (const std::exception& e) {
    return MakeError(ErrorCode::kInternal, std::string("ingest: cannot start thread: ") + e.what());
  }
  return std::unique_ptr<Ingest>(new Ingest(std::move(impl)));
}

void Ingest::Stop() {
  if (!impl_ || impl_->stopped) return;
  impl_->stopped = true;
  impl_->io.stop();
  if (impl_->thread.joinable()) impl_->thread.join();
  for (const auto& l : impl_->listeners) {
    error_code ec;
    l->socket.close(ec);
  }
  std::lock_guard lock(impl_->mailbox_mutex);
  for (auto& [name, mailbox] : impl_->mailboxes) mailbox->Close();
}

std::shared_ptr<Mailbox> Ingest::MailboxFor(const std::string& avatar) {
  return impl_->MailboxFor(avatar);
}

void Ingest::SetFrameObserver(FrameObserver observer) {
  std::lock_guard lock(impl_->observer_mutex);
  impl_->observer = std::move(observer);
}

Status Ingest::BindAvatar(const std::string& listener, const std::string& avatar) {
  Listener* l = impl_->Find(listener);
  if (!l) return MakeError(ErrorCode::kNotFound, "ingest: no listener '" + listener + "'");
  std::lock_guard lock(l->mutex);
  l->options.avatar = avatar;
  return Ok();
}

Status Ingest::BindSender(const std::string& listener, const std::string& sender,
                          const std::string& avatar) {
  Listener* l = impl_->Find(listener);
  if (!l) return MakeError(ErrorCode::kNotFound, "ingest: no listener '" + listener + "'");
  SPLATCAST_ASSIGN_OR_RETURN(Pattern p, ParsePattern(sender));
  std::lock_guard lock(l->mutex);
  auto& opts = l->options.senders;
  size_t i = 0;
  for (; i < opts.size() && opts[i].sender != sender; ++i) {
  }
  if (avatar.empty()) {
    if (i < opts.size()) {
      opts.erase(opts.begin() + i);
      l->bindings.erase(l->bindings.begin() + i);
    }
    return Ok();
  }
  if (i < opts.size()) {
    opts[i].avatar = avatar;
    l->bindings[i].second = avatar;
  } else {
    opts.push_back({sender, avatar});
    l->bindings.emplace_back(p, avatar);
  }
  return Ok();
}

Status Ingest::SetAllowedSenders(const std::string& listener,
                                 const std::vector<std::string>& senders) {
  Listener* l = impl_->Find(listener);
  if (!l) return MakeError(ErrorCode::kNotFound, "ingest: no listener '" + listener + "'");
  SPLATCAST_ASSIGN_OR_RETURN(auto patterns, ParsePatterns(senders));
  std::lock_guard lock(l->mutex);
  l->options.allowed_senders = senders;
  l->allowed = std::move(patterns);
  return Ok();
}

Result<uint16_t> Ingest::Port(const std::string& listener) const {
  const Listener* l = impl_->Find(listener);
  if (!l) return MakeError(ErrorCode::kNotFound, "ingest: no listener '" + listener + "'");
  return l->port;
}

std::vector<ListenerStats> Ingest::Stats() const {
  std::vector<ListenerStats> out;
  for (const auto& l : impl_->listeners) {
    std::lock_guard lock(l->mutex);
    ListenerStats s = l->stats;
    s.avatar = l->options.avatar;
    if (l->last_refused_us != 0) {
      s.last_refused_sender = l->last_refused.to_string();
      s.last_refused_us = l->last_refused_us;
    }
    for (const auto& b : l->options.senders) s.bound_avatars.push_back(b.avatar);
    for (const auto& [key, state] : l->senders) {
      s.senders.push_back(
          {key.first.to_string(), key.second, state.datagrams, state.frames, state.last_seen_us});
    }
    out.push_back(std::move(s));
  }
  return out;
}

// ---- UdpSender.

struct UdpSender::Impl {
  asio::io_context io;
  udp::socket socket{io};
  udp::endpoint target;
};

UdpSender::UdpSender(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
UdpSender::UdpSender(UdpSender&&) noexcept = default;
UdpSender& UdpSender::operator=(UdpSender&&) noexcept = default;
UdpSender::~UdpSender() = default;

Result<UdpSender> UdpSender::Open(const std::string& host, uint16_t port) {
  auto impl = std::make_unique<Impl>();
  error_code ec;
  udp::resolver resolver(impl->io);
  auto results = resolver.resolve(host, std::to_string(port), ec);
  if (ec || results.empty()) {
    return MakeError(ErrorCode::kUnavailable,
                     "udp: cannot resolve '" + host + "': " + (ec ? ec.message() : "no address"));
  }
  impl->target = results.begin()->endpoint();
  impl->socket.open(impl->target.protocol(), ec);
  if (ec) return MakeError(ErrorCode::kUnavailable, "udp: cannot open a socket: " + ec.message());
  return UdpSender(std::move(impl));
}

Status UdpSender::Send(std::span<const std::byte> datagram) {
  error_code ec;
  impl_->socket.send_to(asio::buffer(datagram.data(), datagram.size()), impl_->target, 0, ec);
  if (ec) {
    return MakeError(ErrorCode::kUnavailable,
                     "udp: send to " + Format(impl_->target) + " failed: " + ec.message());
  }
  return Ok();
}

std::string PrometheusText(const std::vector<ListenerStats>& stats) {
  auto escape = [](const std::string& v) {
    std::string out;
    for (char c : v) {
      if (c == '\\' || c == '"') out += '\\';
      if (c == '\n') {
        out += "\\n";
        continue;
      }
      out += c;
    }
    return out;
  };
  std::string out;
  auto family = [&](const char* name, const char* help, auto value) {
    out += std::string("# HELP splatcast_ingest_") + name + " " + help + "\n";
    out += std::string("# TYPE splatcast_ingest_") + name + " counter\n";
    for (const ListenerStats& s : stats) {
      const std::string labels = "listener=\"" + escape(s.name) + "\",protocol=\"" +
                                 std::string(osc::ToString(s.protocol)) + "\"";
      value(s, [&](const std::string& extra, uint64_t v) {
        out += std::string("splatcast_ingest_") + name + "{" + labels + extra + "} " +
               std::to_string(v) + "\n";
      });
    }
  };
  auto simple = [&](const char* name, const char* help, uint64_t ListenerStats::*field) {
    family(name, help, [field](const ListenerStats& s, auto emit) { emit("", s.*field); });
  };
  simple("datagrams_total", "Datagrams read from the socket.", &ListenerStats::datagrams);
  simple("bytes_total", "Bytes read from the socket.", &ListenerStats::bytes);
  family("messages_total", "Decoded messages by kind.", [](const ListenerStats& s, auto emit) {
    for (int k = 0; k < osc::kNumMessageKinds; ++k) {
      emit(",kind=\"" + std::string(osc::ToString(osc::MessageKind(k))) + "\"", s.messages[k]);
    }
  });
  simple("parse_errors_total", "Datagrams rejected as malformed or invalid.",
         &ListenerStats::parse_errors);
  simple("unknown_sender_datagrams_total", "Datagrams from senders neither bound nor allowed.",
         &ListenerStats::unknown_senders);
  simple("rate_limited_datagrams_total", "Datagrams dropped by the flood limits.",
         &ListenerStats::rate_limited);
  simple("kernel_drops_total",
         "Datagrams the kernel dropped before they were read (receive buffer full, SO_RXQ_OVFL).",
         &ListenerStats::kernel_drops);
  simple("frames_committed_total", "Frames published to an avatar mailbox.",
         &ListenerStats::frames_committed);
  simple("frames_dropped_total", "Published frames overwritten before anyone read them.",
         &ListenerStats::frames_dropped);
  return out;
}

Result<std::pair<std::string, uint16_t>> ParseHostPort(std::string_view text) {
  std::string_view host, port;
  if (!text.empty() && text.front() == '[') {
    const size_t close = text.find("]:");
    if (close == std::string_view::npos) {
      return MakeError(ErrorCode::kInvalidArgument,
                       "'" + std::string(text) + "': expected [address]:port");
    }
    host = text.substr(1, close - 1);
    port = text.substr(close + 2);
  } else {
    const size_t colon = text.rfind(':');
    if (colon == std::string_view::npos || text.find(':') != colon) {
      return MakeError(ErrorCode::kInvalidArgument,
                       "'" + std::string(text) + "': expected host:port (IPv6: [address]:port)");
    }
    host = text.substr(0, colon);
    port = text.substr(colon + 1);
  }
  if (host.empty()) {
    return MakeError(ErrorCode::kInvalidArgument, "'" + std::string(text) + "': empty host");
  }
  SPLATCAST_ASSIGN_OR_RETURN(uint16_t p, ParsePort(port, text));
  return std::make_pair(std::string(host), p);
}

}  // namespace splatcast::ingest
