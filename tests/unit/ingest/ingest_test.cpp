// Ingest over real loopback UDP: liblo's oscsend and the replay engine as senders, routing,
// allowlist, rebinding, hostile datagrams and floods. Everything binds 127.0.0.1 on ephemeral
// ports (a stranger sends from 127.0.0.2, which Linux loopback accepts as a source) and is
// bounded in count and time.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <splatcast/core/file.h>
#include <splatcast/dataset/sequence.h>
#include <splatcast/ingest/ingest.h>
#include <splatcast/ingest/replay.h>
#include <splatcast/osc/encode.h>
#include <splatcast/test/support.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <thread>

namespace splatcast::ingest {
namespace {

using namespace std::chrono_literals;
using arkit::BlendshapeFrame;
using osc::Protocol;

template <typename Pred>
bool WaitFor(Pred pred, std::chrono::milliseconds timeout = 10000ms) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    if (pred()) return true;
    std::this_thread::sleep_for(2ms);
  }
  return pred();
}

ListenerOptions Loopback(const std::string& name, Protocol protocol, const std::string& avatar) {
  ListenerOptions l;
  l.name = name;
  l.protocol = protocol;
  l.address = "127.0.0.1";
  l.avatar = avatar;
  return l;
}

std::unique_ptr<Ingest> StartOrDie(Options options) {
  options.stats_log_interval_s = 0;
  auto ingest = Ingest::Start(std::move(options));
  EXPECT_TRUE(ingest.has_value()) << (ingest ? "" : ingest.error().ToString());
  return ingest ? std::move(*ingest) : nullptr;
}

// Collects every published frame (the mailbox only keeps the newest).
struct Collector {
  std::mutex mutex;
  std::vector<std::pair<std::string, BlendshapeFrame>> frames;
  void Attach(Ingest& ingest) {
    ingest.SetFrameObserver([this](const std::string& avatar, const BlendshapeFrame& f) {
      std::lock_guard lock(mutex);
      frames.emplace_back(avatar, f);
    });
  }
  size_t Count() {
    std::lock_guard lock(mutex);
    return frames.size();
  }
};

std::vector<std::byte> Capture(const std::string& name) {
  auto bytes = core::ReadFileBytes(test::TestDataDir() / "osc" / (name + ".bin"));
  EXPECT_TRUE(bytes.has_value()) << name;
  std::vector<std::byte> out;
  if (bytes) {
    for (uint8_t b : *bytes) out.push_back(std::byte(b));
  }
  return out;
}

BlendshapeFrame Frame(int i) {
  BlendshapeFrame f;
  for (int k = 0; k < arkit::kNumBlendshapes; ++k)
    f.weights[k] = float((k * 7 + i * 13) % 101) / 100.0f;
  f.head_rotation = {0.01f * i, -0.02f * i, 0.03f};
  f.left_eye = {0.05f, -0.01f * i};
  f.right_eye = {0.04f, 0.01f * i};
  f.head_translation = {0.01f, 0.02f, -0.35f};
  f.has_head_rotation = f.has_eyes = f.has_head_translation = true;
  f.timestamp_s = i / 30.0;
  return f;
}

// A UDP socket bound to a chosen loopback source address (127.0.0.x), sending to 127.0.0.1.
class BoundSender {
 public:
  BoundSender(const char* source, uint16_t port) : fd_(::socket(AF_INET, SOCK_DGRAM, 0)) {
    sockaddr_in local{};
    local.sin_family = AF_INET;
    ::inet_pton(AF_INET, source, &local.sin_addr);
    bound_ = fd_ >= 0 && ::bind(fd_, reinterpret_cast<sockaddr*>(&local), sizeof(local)) == 0;
    target_.sin_family = AF_INET;
    target_.sin_port = htons(port);
    target_.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  }
  ~BoundSender() {
    if (fd_ >= 0) ::close(fd_);
  }
  BoundSender(const BoundSender&) = delete;
  BoundSender& operator=(const BoundSender&) = delete;
  bool ok() const { return bound_; }
  bool Send(std::span<const std::byte> d) {
    return ::sendto(fd_, d.data(), d.size(), 0, reinterpret_cast<const sockaddr*>(&target_),
                    sizeof(target_)) == ssize_t(d.size());
  }
  // `count` copies of `d` with sendmmsg; returns how many the kernel took.
  int SendCopies(std::span<const std::byte> d, int count) {
    std::vector<iovec> iov{size_t(count)};
    std::vector<mmsghdr> msgs{size_t(count)};
    for (size_t i = 0; i < size_t(count); ++i) {
      iov[i] = {const_cast<std::byte*>(d.data()), d.size()};
      msgs[i].msg_hdr = {};
      msgs[i].msg_hdr.msg_name = &target_;
      msgs[i].msg_hdr.msg_namelen = sizeof(target_);
      msgs[i].msg_hdr.msg_iov = &iov[i];
      msgs[i].msg_hdr.msg_iovlen = 1;
    }
    const int n = ::sendmmsg(fd_, msgs.data(), unsigned(count), 0);
    return n < 0 ? 0 : n;
  }

 private:
  int fd_;
  bool bound_ = false;
  sockaddr_in target_{};
};

// ---- LatestValue (core/latest_value.h, owned by ingest).

TEST(LatestValue, NewestWinsAndDropsAreReported) {
  core::LatestValue<int> box;
  EXPECT_EQ(box.Version(), 0u);
  EXPECT_FALSE(box.Get().has_value());
  EXPECT_FALSE(box.Publish(1));  // nothing overwritten
  EXPECT_TRUE(box.Publish(2));   // 1 was never read
  auto v = box.Get();
  ASSERT_TRUE(v.has_value());
  EXPECT_EQ(v->value, 2);
  EXPECT_EQ(v->version, 2u);
  EXPECT_FALSE(box.Publish(3));  // 2 was read
  EXPECT_FALSE(box.GetIfNewer(3).has_value());
  EXPECT_EQ(box.GetIfNewer(2)->value, 3);
}

TEST(LatestValue, WaitNewerWakesOnPublishTimesOutAndCloses) {
  core::LatestValue<int> box;
  EXPECT_FALSE(box.WaitNewer(0, 10ms).has_value());
  std::thread producer([&] {
    std::this_thread::sleep_for(20ms);
    box.Publish(42);
  });
  auto v = box.WaitNewer(0, 2s);
  producer.join();
  ASSERT_TRUE(v.has_value());
  EXPECT_EQ(v->value, 42);
  std::thread closer([&] {
    std::this_thread::sleep_for(20ms);
    box.Close();
  });
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_FALSE(box.WaitNewer(v->version, 5s).has_value());
  closer.join();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 2s);
}

// ---- Options.

TEST(IngestOptions, ValidateNamesTheBadKey) {
  auto check = [](Options o, const std::string& needle) {
    Status st = o.Validate();
    ASSERT_FALSE(st.has_value()) << needle;
    EXPECT_EQ(st.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(st.error().message.find(needle), std::string::npos) << st.error().message;
  };
  Options ok;
  ok.listeners = {Loopback("a", Protocol::kFaceCap, "x"), Loopback("b", Protocol::kVmc, "y")};
  ok.listeners[0].allowed_senders = {"127.0.0.1", "10.0.0.0/8", "[::1]:9000", "fd00::/8",
                                     "192.168.1.2:5000"};
  ok.listeners[1].senders = {{"192.168.1.3", "z"}};
  EXPECT_TRUE(ok.Validate().has_value());

  Options o = ok;
  o.listeners[1].name = "a";
  check(o, "listeners[1].name: 'a' used twice");
  o = ok;
  o.listeners[0].port = o.listeners[1].port = 9000;
  check(o, "listeners[1].port: 9000 already used by 'a'");
  o = ok;
  o.listeners[0].address = "not-an-ip";
  check(o, "listeners[0].address");
  o = ok;
  o.listeners[0].allowed_senders = {"300.1.1.1"};
  check(o, "listeners[0].allowed_senders[0]");
  o = ok;
  o.listeners[0].allowed_senders = {"10.0.0.0/33"};
  check(o, "prefix longer");
  o = ok;
  o.listeners[0].allowed_senders = {"1.2.3.4:99999"};
  check(o, "port out of range");
  o = ok;
  o.listeners[1].senders[0].avatar = "";
  check(o, "senders[0].avatar");
  o = ok;
  o.max_datagrams_per_sender = 0;
  check(o, "max_datagrams_per_sender");
  o = ok;
  o.decoder.commit_timeout_us = 0;
  check(o, "decoder.commit_timeout_us");
}

TEST(IngestOptions, ParseHostPort) {
  auto a = ParseHostPort("127.0.0.1:9000");
  ASSERT_TRUE(a.has_value());
  EXPECT_EQ(a->first, "127.0.0.1");
  EXPECT_EQ(a->second, 9000);
  auto b = ParseHostPort("[::1]:39539");
  ASSERT_TRUE(b.has_value());
  EXPECT_EQ(b->first, "::1");
  EXPECT_EQ(b->second, 39539);
  EXPECT_EQ(ParseHostPort("localhost:11111")->first, "localhost");
  for (const char* bad : {"", "9000", "host:", ":9000", "::1:9000", "h:0", "h:70000", "h:9x"}) {
    EXPECT_FALSE(ParseHostPort(bad).has_value()) << bad;
  }
}

TEST(Ingest, BindFailureNamesThePort) {
  Options a;
  a.listeners = {Loopback("first", Protocol::kFaceCap, "x")};
  auto first = StartOrDie(a);
  ASSERT_TRUE(first);
  Options b;
  b.listeners = {Loopback("second", Protocol::kFaceCap, "x")};
  b.listeners[0].port = *first->Port("first");
  auto second = Ingest::Start(b);
  ASSERT_FALSE(second.has_value());
  EXPECT_EQ(second.error().code, ErrorCode::kUnavailable);
  EXPECT_NE(second.error().message.find(std::to_string(b.listeners[0].port)), std::string::npos);
  EXPECT_FALSE(first->Port("nope").has_value());
}

// ---- Real oscsend → mailbox.

TEST(IngestLoopback, OscsendFaceCapFrameArrivesInTheMailbox) {
  if (!std::filesystem::exists("/usr/bin/oscsend")) GTEST_SKIP() << "liblo-tools not installed";
  Options options;
  options.listeners = {Loopback("facecap", Protocol::kFaceCap, "alice")};
  // One oscsend process per message is slow (~10 ms each): keep the commit timer out of the way
  // so that /W 51 (tongueOut) is what commits the frame.
  options.decoder.commit_timeout_us = 5'000'000;
  auto ingest = StartOrDie(options);
  ASSERT_TRUE(ingest);
  auto mailbox = ingest->MailboxFor("alice");
  const std::string port = std::to_string(*ingest->Port("facecap"));
  const std::string send = "/usr/bin/oscsend 127.0.0.1 " + port;
  ASSERT_EQ(test::RunCommand(send + " /HR fff 10.0 0.0 0.0"), 0);
  ASSERT_EQ(test::RunCommand(send + " /W if 24 0.75"), 0);  // jawOpen
  ASSERT_EQ(test::RunCommand(send + " /W if 13 1.0"), 0);   // eyeBlink_L
  ASSERT_EQ(test::RunCommand(send + " /W if 51 0.0"), 0);   // tongueOut: commit
  auto frame = mailbox->WaitNewer(0, 10s);
  ASSERT_TRUE(frame.has_value());
  EXPECT_FLOAT_EQ(frame->value.weights[17], 0.75f);
  EXPECT_FLOAT_EQ(frame->value.weights[0], 1.0f);
  EXPECT_NEAR(frame->value.head_rotation[0], 10.0f * 3.14159265f / 180.0f, 1e-5);
  EXPECT_GT(frame->value.receive_time_us, 0);
  auto stats = ingest->Stats();
  ASSERT_EQ(stats.size(), 1u);
  EXPECT_EQ(stats[0].datagrams, 4u);
  EXPECT_EQ(stats[0].frames_committed, 1u);
  EXPECT_EQ(stats[0].messages[int(osc::MessageKind::kBlendWeight)], 3u);
  EXPECT_EQ(stats[0].messages[int(osc::MessageKind::kHeadRotation)], 1u);
  ASSERT_EQ(stats[0].senders.size(), 1u);
  EXPECT_EQ(stats[0].senders[0].avatar, "alice");
  EXPECT_EQ(stats[0].senders[0].address, "127.0.0.1");
  const std::string metrics = PrometheusText(stats);
  EXPECT_NE(metrics.find("# TYPE splatcast_ingest_datagrams_total counter\n"), std::string::npos);
  EXPECT_NE(metrics.find(
                "splatcast_ingest_datagrams_total{listener=\"facecap\",protocol=\"facecap\"} 4\n"),
            std::string::npos)
      << metrics;
  EXPECT_NE(
      metrics.find("splatcast_ingest_messages_total{listener=\"facecap\",protocol=\"facecap\","
                   "kind=\"blend_weight\"} 3\n"),
      std::string::npos);
  EXPECT_NE(
      metrics.find(
          "splatcast_ingest_frames_committed_total{listener=\"facecap\",protocol=\"facecap\"} 1\n"),
      std::string::npos);
  EXPECT_NE(
      metrics.find(
          "splatcast_ingest_kernel_drops_total{listener=\"facecap\",protocol=\"facecap\"} 0\n"),
      std::string::npos);
}

TEST(IngestLoopback, OscsendVmcBlendAndApply) {
  if (!std::filesystem::exists("/usr/bin/oscsend")) GTEST_SKIP() << "liblo-tools not installed";
  Options options;
  options.listeners = {Loopback("vmc", Protocol::kVmc, "bob")};
  auto ingest = StartOrDie(options);
  ASSERT_TRUE(ingest);
  const std::string send = "/usr/bin/oscsend 127.0.0.1 " + std::to_string(*ingest->Port("vmc"));
  ASSERT_EQ(test::RunCommand(send + " /VMC/Ext/Blend/Val sf EyeBlinkRight 0.625"), 0);
  ASSERT_EQ(test::RunCommand(send + " /VMC/Ext/Blend/Apply"), 0);
  auto frame = ingest->MailboxFor("bob")->WaitNewer(0, 10s);
  ASSERT_TRUE(frame.has_value());
  EXPECT_FLOAT_EQ(frame->value.weights[7], 0.625f);
}

// ---- Replay → ingest round trip, all four protocols.

TEST(IngestLoopback, ReplayRoundTripsASequenceForEveryProtocol) {
  std::vector<BlendshapeFrame> sequence;
  for (int i = 0; i < 12; ++i) sequence.push_back(Frame(i));
  for (Protocol protocol :
       {Protocol::kFaceCap, Protocol::kVmc, Protocol::kLiveLinkFace, Protocol::kIFacialMocap}) {
    SCOPED_TRACE(std::string(osc::ToString(protocol)));
    Options options;
    options.listeners = {Loopback("in", protocol, "avatar")};
    auto ingest = StartOrDie(options);
    ASSERT_TRUE(ingest);
    Collector collector;
    collector.Attach(*ingest);
    ReplayOptions replay;
    replay.protocol = protocol;
    replay.port = *ingest->Port("in");
    replay.rate = 240;  // fast but paced: 12 frames in 50 ms
    auto stats = Replay(sequence, replay);
    ASSERT_TRUE(stats.has_value()) << stats.error().ToString();
    EXPECT_EQ(stats->frames, 12);
    EXPECT_GE(stats->seconds, 11.0 / 240.0 - 1e-3);  // timing was honoured
    ASSERT_TRUE(WaitFor([&] { return collector.Count() >= sequence.size(); }));
    std::lock_guard lock(collector.mutex);
    ASSERT_EQ(collector.frames.size(), sequence.size());
    const float tol = protocol == Protocol::kIFacialMocap ? 0.005f + 1e-6f : 1e-6f;
    for (size_t i = 0; i < sequence.size(); ++i) {
      const auto& [avatar, got] = collector.frames[i];
      EXPECT_EQ(avatar, "avatar");
      EXPECT_EQ(got.sequence, i + 1);
      for (int k = 0; k < arkit::kNumBlendshapes; ++k) {
        ASSERT_NEAR(got.weights[k], sequence[i].weights[k], tol) << "frame " << i << " w" << k;
      }
      for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR(got.head_rotation[k], sequence[i].head_rotation[k], 1e-4);
      }
      EXPECT_NEAR(got.left_eye[1], sequence[i].left_eye[1], 1e-4);
      EXPECT_NEAR(got.right_eye[1], sequence[i].right_eye[1], 1e-4);
      if (protocol == Protocol::kVmc) {  // stamped with the send time (Unix seconds)
        EXPECT_GT(got.timestamp_s, 1.6e9);
      }
    }
    auto s = ingest->Stats()[0];
    EXPECT_EQ(s.parse_errors, 0u);
    EXPECT_EQ(s.frames_committed, sequence.size());
    EXPECT_EQ(s.kernel_drops, 0u);
    EXPECT_GT(s.receive_buffer_bytes, 0);
  }
}

TEST(IngestLoopback, ReplayLoopsAndStops) {
  Options options;
  options.listeners = {Loopback("in", Protocol::kLiveLinkFace, "a")};
  auto ingest = StartOrDie(options);
  ASSERT_TRUE(ingest);
  ReplayOptions replay;
  replay.protocol = Protocol::kLiveLinkFace;
  replay.port = *ingest->Port("in");
  replay.rate = 500;
  replay.loop = true;
  replay.max_frames = 7;
  std::vector<BlendshapeFrame> two = {Frame(0), Frame(1)};
  auto stats = Replay(two, replay);
  ASSERT_TRUE(stats.has_value());
  EXPECT_EQ(stats->frames, 7);
  std::atomic<int> polls{0};
  replay.max_frames = 0;
  replay.should_stop = [&] { return ++polls > 5; };
  stats = Replay(two, replay);
  ASSERT_TRUE(stats.has_value());
  EXPECT_EQ(stats->frames, 5);
  EXPECT_FALSE(Replay({}, replay).has_value());
  replay.rate = -1;
  EXPECT_FALSE(Replay(two, replay).has_value());
}

// ---- Routing, allowlist, rebinding.

TEST(IngestRouting, AllowlistUnknownSendersAndRebinding) {
  Options options;
  options.listeners = {Loopback("llf", Protocol::kLiveLinkFace, "a")};
  options.listeners[0].allowed_senders = {"10.1.2.3"};  // not us
  auto ingest = StartOrDie(options);
  ASSERT_TRUE(ingest);
  auto sender = UdpSender::Open("127.0.0.1", *ingest->Port("llf"));
  ASSERT_TRUE(sender.has_value());
  const osc::Datagram packet = osc::EncodeLiveLinkFace(Frame(3));
  auto stats = [&] { return ingest->Stats()[0]; };

  ASSERT_TRUE(sender->Send(packet).has_value());
  ASSERT_TRUE(WaitFor([&] { return stats().unknown_senders == 1; }));
  EXPECT_EQ(stats().frames_committed, 0u);
  EXPECT_EQ(ingest->MailboxFor("a")->Version(), 0u);

  ASSERT_TRUE(ingest->SetAllowedSenders("llf", {"127.0.0.0/8"}).has_value());
  ASSERT_TRUE(sender->Send(packet).has_value());
  ASSERT_TRUE(WaitFor([&] { return ingest->MailboxFor("a")->Version() == 1; }));

  ASSERT_TRUE(ingest->BindSender("llf", "127.0.0.1", "b").has_value());
  ASSERT_TRUE(sender->Send(packet).has_value());
  ASSERT_TRUE(WaitFor([&] { return ingest->MailboxFor("b")->Version() == 1; }));
  EXPECT_EQ(ingest->MailboxFor("a")->Version(), 1u);
  ASSERT_EQ(stats().senders.size(), 2u);  // state for (127.0.0.1, a) and (127.0.0.1, b)

  // Sender binding wins even when the allowlist no longer matches.
  ASSERT_TRUE(ingest->SetAllowedSenders("llf", {"10.1.2.3"}).has_value());
  ASSERT_TRUE(sender->Send(packet).has_value());
  ASSERT_TRUE(WaitFor([&] { return ingest->MailboxFor("b")->Version() == 2; }));

  // Unbind the sender and the port: unknown again.
  ASSERT_TRUE(ingest->BindSender("llf", "127.0.0.1", "").has_value());
  ASSERT_TRUE(ingest->BindAvatar("llf", "").has_value());
  ASSERT_TRUE(ingest->SetAllowedSenders("llf", {}).has_value());
  ASSERT_TRUE(sender->Send(packet).has_value());
  ASSERT_TRUE(WaitFor([&] { return stats().unknown_senders == 2; }));
  // Rebinding the port avatar to "c" with anyone allowed.
  ASSERT_TRUE(ingest->BindAvatar("llf", "c").has_value());
  ASSERT_TRUE(sender->Send(packet).has_value());
  ASSERT_TRUE(WaitFor([&] { return ingest->MailboxFor("c")->Version() == 1; }));
  EXPECT_EQ(stats().frames_committed, 4u);

  EXPECT_EQ(ingest->BindAvatar("nope", "x").error().code, ErrorCode::kNotFound);
  EXPECT_EQ(ingest->BindSender("llf", "1.2.3", "x").error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(ingest->SetAllowedSenders("llf", {"x"}).error().code, ErrorCode::kInvalidArgument);
}

TEST(IngestRouting, TwoListenersTwoAvatarsAndFrameDrops) {
  Options options;
  options.listeners = {Loopback("p1", Protocol::kIFacialMocap, "left"),
                       Loopback("p2", Protocol::kLiveLinkFace, "right")};
  auto ingest = StartOrDie(options);
  ASSERT_TRUE(ingest);
  auto s1 = UdpSender::Open("127.0.0.1", *ingest->Port("p1"));
  auto s2 = UdpSender::Open("127.0.0.1", *ingest->Port("p2"));
  ASSERT_TRUE(s1 && s2);
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(s1->Send(osc::EncodeIFacialMocap(Frame(i))).has_value());
  ASSERT_TRUE(s2->Send(osc::EncodeLiveLinkFace(Frame(5))).has_value());
  auto left = ingest->MailboxFor("left");
  auto right = ingest->MailboxFor("right");
  ASSERT_TRUE(WaitFor([&] { return left->Version() == 3 && right->Version() == 1; }));
  EXPECT_NEAR(left->Get()->value.weights[9], Frame(2).weights[9], 0.006f);
  EXPECT_FLOAT_EQ(right->Get()->value.weights[9], Frame(5).weights[9]);
  // Nobody read "left" between the three frames: two were dropped.
  ASSERT_TRUE(WaitFor([&] { return ingest->Stats()[0].frames_dropped == 2; }));
  EXPECT_EQ(ingest->Stats()[1].frames_dropped, 0u);
}

// ---- Hostile traffic: counted, and the listener keeps serving.

TEST(IngestHostile, MalformedDatagramsAreCountedAndServiceContinues) {
  Options options;
  options.listeners = {Loopback("fc", Protocol::kFaceCap, "a"),
                       Loopback("llf", Protocol::kLiveLinkFace, "b"),
                       Loopback("ifm", Protocol::kIFacialMocap, "c")};
  auto ingest = StartOrDie(options);
  ASSERT_TRUE(ingest);
  auto fc = UdpSender::Open("127.0.0.1", *ingest->Port("fc"));
  auto llf = UdpSender::Open("127.0.0.1", *ingest->Port("llf"));
  auto ifm = UdpSender::Open("127.0.0.1", *ingest->Port("ifm"));
  ASSERT_TRUE(fc && llf && ifm);
  int fc_bad = 0, llf_bad = 0;
  for (const char* name : {"hostile_nested_bundles", "hostile_bundle_size", "hostile_w_nan",
                           "llf_v6", "ifacialmocap_sample"}) {
    ASSERT_TRUE(fc->Send(Capture(name)).has_value());
    ++fc_bad;
  }
  const auto good_llf = Capture("llf_v6");
  for (size_t n = 0; n < good_llf.size(); n += 7) {  // truncations; n == 0 is an empty datagram
    ASSERT_TRUE(llf->Send(std::span(good_llf.data(), n)).has_value());
    ++llf_bad;
  }
  ASSERT_TRUE(llf->Send(Capture("llf_huge_length")).has_value());
  ++llf_bad;
  std::vector<std::byte> junk(1400, std::byte{0xAB});
  ASSERT_TRUE(ifm->Send(junk).has_value());
  ASSERT_TRUE(ifm->Send(std::vector<std::byte>(60000, std::byte{'|'})).has_value());
  ASSERT_TRUE(WaitFor([&] {
    auto s = ingest->Stats();
    return int(s[0].parse_errors) == fc_bad && int(s[1].parse_errors) == llf_bad &&
           s[2].parse_errors == 2;
  })) << ingest->Stats()[1].parse_errors
      << " of " << llf_bad;
  auto s = ingest->Stats();
  EXPECT_FALSE(s[0].last_error.empty());
  EXPECT_NE(s[1].last_error.find("livelink"), std::string::npos);
  EXPECT_EQ(s[0].frames_committed + s[1].frames_committed + s[2].frames_committed, 0u);
  // Still serving: a good packet on each.
  ASSERT_TRUE(llf->Send(good_llf).has_value());
  ASSERT_TRUE(ifm->Send(Capture("ifacialmocap_sample")).has_value());
  const auto fc_frame = osc::EncodeFaceCap(Frame(1));
  ASSERT_TRUE(fc_frame.has_value());
  for (const auto& d : *fc_frame) ASSERT_TRUE(fc->Send(d).has_value());
  ASSERT_TRUE(WaitFor([&] {
    return ingest->MailboxFor("a")->Version() == 1 && ingest->MailboxFor("b")->Version() == 1 &&
           ingest->MailboxFor("c")->Version() == 1;
  }));
  EXPECT_FLOAT_EQ(ingest->MailboxFor("b")->Get()->value.weights[17], 0.6f);
  EXPECT_FLOAT_EQ(ingest->MailboxFor("c")->Get()->value.weights[17], 0.12f);
}

TEST(IngestHostile, FloodIsRateLimitedAndTheListenerRecovers) {
  Options options;
  options.listeners = {Loopback("fc", Protocol::kFaceCap, "a")};
  options.max_datagrams_per_sender = 2000;  // burst 200
  auto ingest = StartOrDie(options);
  ASSERT_TRUE(ingest);
  auto sender = UdpSender::Open("127.0.0.1", *ingest->Port("fc"));
  ASSERT_TRUE(sender.has_value());
  const auto w = osc::EncodeFaceCap(Frame(0))->back();  // /W 51: commits a frame each
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < 5000; ++i) (void)sender->Send(w);
  const double flood_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(WaitFor([&] {
    auto s = ingest->Stats()[0];
    return s.rate_limited + s.frames_committed + 0 >= 1 && s.datagrams > 0;
  }));
  std::this_thread::sleep_for(100ms);
  auto s = ingest->Stats()[0];
  // Far fewer frames than datagrams got through: the bucket allows burst + rate * time.
  EXPECT_GT(s.rate_limited, 0u);
  EXPECT_LE(double(s.frames_committed), 200 + 2000 * (flood_s + 0.2) + 1);
  EXPECT_EQ(s.frames_committed + s.rate_limited, s.datagrams);
  // After the flood the bucket refills and frames flow again.
  std::this_thread::sleep_for(150ms);
  const uint64_t before = ingest->MailboxFor("a")->Version();
  ASSERT_TRUE(sender->Send(w).has_value());
  ASSERT_TRUE(WaitFor([&] { return ingest->MailboxFor("a")->Version() > before; }));
}

// Issue #15 item 8: the listener's bucket used to be charged before the route, so a stranger
// flooding above it starved an allowed phone. The listener limit here (10k/s) is well under the
// flood (paced at 50k/s, 5x) and well over the phone (57 datagrams a frame at 60 Hz, 3.4k/s).
TEST(IngestFlood, StrangerFloodDoesNotCostAnAllowedSenderItsFrames) {
  Options options;
  options.listeners = {Loopback("fc", Protocol::kFaceCap, "a")};
  options.listeners[0].allowed_senders = {"127.0.0.1"};
  options.max_datagrams_per_listener = 10000;  // burst 1000
  auto ingest = StartOrDie(options);
  ASSERT_TRUE(ingest);
  const uint16_t port = *ingest->Port("fc");
  BoundSender phone("127.0.0.1", port);
  BoundSender stranger("127.0.0.2", port);
  ASSERT_TRUE(phone.ok() && stranger.ok()) << "cannot bind 127.0.0.2 on loopback";
  const auto w51 = osc::EncodeFaceCap(Frame(0))->back();  // well-formed: commits a frame if routed

  std::atomic<bool> stop{false};
  std::atomic<int64_t> flood_sent{0};
  const auto flood_start = std::chrono::steady_clock::now();
  std::thread flood([&] {
    constexpr int kBatch = 50;  // 1,000 batches a second: 50k datagrams/s
    auto next = std::chrono::steady_clock::now();
    while (!stop) {
      flood_sent += stranger.SendCopies(w51, kBatch);
      next += 1ms;
      std::this_thread::sleep_until(next);
    }
  });
  std::this_thread::sleep_for(100ms);  // the flood is on before the phone starts
  constexpr int kFrames = 30;          // 0.5 s at 60 Hz
  int phone_datagrams = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < kFrames; ++i) {
    const auto datagrams = osc::EncodeFaceCap(Frame(i));
    ASSERT_TRUE(datagrams.has_value());
    for (const auto& d : *datagrams) {
      ASSERT_TRUE(phone.Send(d));
      ++phone_datagrams;
    }
    std::this_thread::sleep_until(t0 + (i + 1) * std::chrono::microseconds(16667));
  }
  std::this_thread::sleep_for(50ms);
  stop = true;
  flood.join();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - flood_start).count();
  // Everything sent is read or dropped by the kernel (and counted) well within the timeout.
  EXPECT_TRUE(WaitFor(
      [&] {
        auto s = ingest->Stats()[0];
        return s.datagrams + s.kernel_drops >= uint64_t(phone_datagrams + flood_sent);
      },
      5000ms));
  const auto s = ingest->Stats()[0];
  std::printf(
      "stranger: %lld datagrams (%.0f/s); phone: %d datagrams, %d frames sent, %llu "
      "committed; unknown %llu, rate-limited %llu, kernel drops %llu\n",
      (long long)flood_sent.load(), double(flood_sent) / seconds, phone_datagrams, kFrames,
      (unsigned long long)s.frames_committed, (unsigned long long)s.unknown_senders,
      (unsigned long long)s.rate_limited, (unsigned long long)s.kernel_drops);
  EXPECT_GT(double(flood_sent) / seconds, 2.0 * options.max_datagrams_per_listener);
  EXPECT_EQ(s.frames_committed, uint64_t(kFrames)) << "kernel drops: " << s.kernel_drops;
  EXPECT_EQ(s.rate_limited, 0u);  // strangers are refused, never charged
  EXPECT_EQ(s.unknown_senders + s.kernel_drops, uint64_t(flood_sent));
  EXPECT_EQ(s.parse_errors, 0u);
  ASSERT_EQ(s.senders.size(), 1u);  // no decoder state for the stranger
  EXPECT_EQ(s.senders[0].address, "127.0.0.1");
  EXPECT_EQ(s.senders[0].frames, uint64_t(kFrames));
}

// Without an allowlist everyone is routed, and the listener's bucket still bounds the decoder
// work of a flood that gets past the per-sender limit (here: a per-sender limit above it).
TEST(IngestFlood, ListenerLimitStillBoundsAnOpenListener) {
  Options options;
  options.listeners = {Loopback("fc", Protocol::kFaceCap, "a")};
  options.max_datagrams_per_sender = 1e6;
  options.max_datagrams_per_listener = 1000;  // burst 100
  auto ingest = StartOrDie(options);
  ASSERT_TRUE(ingest);
  BoundSender sender("127.0.0.2", *ingest->Port("fc"));
  ASSERT_TRUE(sender.ok());
  const auto w51 = osc::EncodeFaceCap(Frame(0))->back();
  const auto t0 = std::chrono::steady_clock::now();
  int sent = 0;
  for (int i = 0; i < 100; ++i) sent += sender.SendCopies(w51, 50);
  ASSERT_TRUE(WaitFor([&] {
    auto s = ingest->Stats()[0];
    return s.datagrams + s.kernel_drops >= uint64_t(sent);
  }));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto s = ingest->Stats()[0];
  EXPECT_GT(s.rate_limited, 0u);
  EXPECT_LE(double(s.frames_committed), 100 + 1000 * seconds + 1);
  EXPECT_EQ(s.unknown_senders, 0u);
  // Reading paused and resumed: the listener serves again once the bucket refills.
  std::this_thread::sleep_for(150ms);
  const uint64_t before = ingest->MailboxFor("a")->Version();
  ASSERT_TRUE(sender.Send(w51));
  ASSERT_TRUE(WaitFor([&] { return ingest->MailboxFor("a")->Version() > before; }));
}

// SO_RXQ_OVFL: a listener with a tiny receive buffer whose thread is held (in the frame observer,
// which runs on the ingest thread) while a burst arrives; the kernel drops what does not fit and
// reports the count with the next datagram read.
TEST(IngestFlood, KernelDropsAreCountedFromSoRxqOvfl) {
  Options options;
  options.listeners = {Loopback("fc", Protocol::kFaceCap, "a")};
  options.receive_buffer_bytes = 4096;  // the kernel doubles it, and keeps a few datagrams
  options.max_datagrams_per_sender = 1e6;
  options.max_datagrams_per_listener = 1e6;
  auto ingest = StartOrDie(options);
  ASSERT_TRUE(ingest);
  EXPECT_GT(ingest->Stats()[0].receive_buffer_bytes, 0);
  EXPECT_LT(ingest->Stats()[0].receive_buffer_bytes, 65536);
  std::mutex mutex;
  std::condition_variable cv;
  bool held = false, release = false;
  ingest->SetFrameObserver([&](const std::string&, const BlendshapeFrame&) {
    std::unique_lock lock(mutex);
    if (release) return;
    held = true;
    cv.notify_all();
    cv.wait_for(lock, 10s, [&] { return release; });
  });
  BoundSender sender("127.0.0.1", *ingest->Port("fc"));
  ASSERT_TRUE(sender.ok());
  const auto w51 = osc::EncodeFaceCap(Frame(0))->back();
  ASSERT_TRUE(sender.Send(w51));
  {
    std::unique_lock lock(mutex);
    ASSERT_TRUE(cv.wait_for(lock, 10s, [&] { return held; }));
  }
  EXPECT_EQ(ingest->Stats()[0].kernel_drops, 0u);
  int burst = 0;
  for (int i = 0; i < 40; ++i) burst += sender.SendCopies(w51, 50);
  {
    std::lock_guard lock(mutex);
    release = true;
  }
  cv.notify_all();
  // The drop count rides on the next datagram queued after the drops: send one more.
  ASSERT_TRUE(WaitFor([&] { return ingest->Stats()[0].datagrams > 1; }));
  std::this_thread::sleep_for(20ms);
  ASSERT_TRUE(sender.Send(w51));
  const uint64_t sent = uint64_t(burst) + 2;
  ASSERT_TRUE(WaitFor([&] {
    auto s = ingest->Stats()[0];
    return s.kernel_drops > 0 && s.datagrams + s.kernel_drops >= sent;
  })) << "datagrams "
      << ingest->Stats()[0].datagrams << ", kernel drops " << ingest->Stats()[0].kernel_drops
      << " of " << sent;
  const auto s = ingest->Stats()[0];
  std::printf("burst of %d into SO_RCVBUF %d: %llu read, %llu dropped by the kernel\n", burst,
              s.receive_buffer_bytes, (unsigned long long)s.datagrams,
              (unsigned long long)s.kernel_drops);
  EXPECT_EQ(s.datagrams + s.kernel_drops, sent);  // loopback loses nothing before the socket
  EXPECT_EQ(s.frames_committed, s.datagrams);
  EXPECT_NE(PrometheusText(ingest->Stats())
                .find("splatcast_ingest_kernel_drops_total{listener=\"fc\",protocol=\"facecap\"} " +
                      std::to_string(s.kernel_drops) + "\n"),
            std::string::npos);
}

TEST(IngestTimer, FaceCapWithoutTongueOutCommitsOnTheTimer) {
  Options options;
  options.listeners = {Loopback("fc", Protocol::kFaceCap, "a")};
  options.decoder.commit_timeout_us = 20000;
  auto ingest = StartOrDie(options);
  ASSERT_TRUE(ingest);
  auto sender = UdpSender::Open("127.0.0.1", *ingest->Port("fc"));
  ASSERT_TRUE(sender.has_value());
  auto datagrams = *osc::EncodeFaceCap(Frame(4));
  datagrams.pop_back();  // no /W 51
  for (const auto& d : datagrams) ASSERT_TRUE(sender->Send(d).has_value());
  auto frame = ingest->MailboxFor("a")->WaitNewer(0, 10s);
  ASSERT_TRUE(frame.has_value());
  EXPECT_FLOAT_EQ(frame->value.weights[17], Frame(4).weights[17]);
  EXPECT_EQ(frame->value.weights[51], 0.0f);  // tongueOut never sent
  EXPECT_EQ(ingest->Stats()[0].frames_committed, 1u);
}

TEST(Ingest, StopClosesMailboxesAndIsIdempotent) {
  Options options;
  options.listeners = {Loopback("fc", Protocol::kFaceCap, "a")};
  auto ingest = StartOrDie(options);
  ASSERT_TRUE(ingest);
  auto mailbox = ingest->MailboxFor("a");
  std::thread stopper([&] {
    std::this_thread::sleep_for(20ms);
    ingest->Stop();
  });
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_FALSE(mailbox->WaitNewer(0, 5s).has_value());
  stopper.join();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 2s);
  ingest->Stop();
}

}  // namespace
}  // namespace splatcast::ingest

// ---- The `splatcast replay` command itself, reading a recording through src/dataset.

namespace splatcast::ingest {
namespace {

TEST(ReplayCommand, SendsARecordingAsEveryProtocol) {
  const auto tool = test::BinaryDir() / "tools" / "splatcast";
  if (!std::filesystem::exists(tool)) GTEST_SKIP() << "splatcast tool not built";
  const auto dir = test::ScratchDir();
  const auto csv = dir / "rec.csv";
  std::vector<BlendshapeFrame> sequence;
  {
    auto writer = dataset::RecordingWriter::Open(csv);
    ASSERT_TRUE(writer.has_value()) << writer.error().ToString();
    for (int i = 0; i < 8; ++i) {
      sequence.push_back(Frame(i));
      ASSERT_TRUE(writer->Append(sequence.back()).has_value());
    }
    ASSERT_TRUE(writer->Close().has_value());
  }
  for (Protocol protocol :
       {Protocol::kFaceCap, Protocol::kVmc, Protocol::kLiveLinkFace, Protocol::kIFacialMocap}) {
    SCOPED_TRACE(std::string(osc::ToString(protocol)));
    Options options;
    options.listeners = {Loopback("in", protocol, "avatar")};
    auto ingest = StartOrDie(options);
    ASSERT_TRUE(ingest);
    Collector collector;
    collector.Attach(*ingest);
    const std::string cmd = tool.string() + " replay " + csv.string() +
                            " --to 127.0.0.1:" + std::to_string(*ingest->Port("in")) + " --as " +
                            std::string(osc::ToString(protocol)) + " --rate 200 > " +
                            (dir / "out.txt").string() + " 2>&1";
    ASSERT_EQ(test::RunCommand(cmd), 0) << *core::ReadFileText(dir / "out.txt");
    ASSERT_TRUE(WaitFor([&] { return collector.Count() >= sequence.size(); }));
    std::lock_guard lock(collector.mutex);
    ASSERT_EQ(collector.frames.size(), sequence.size());
    const float tol = protocol == Protocol::kIFacialMocap ? 0.0051f : 1e-5f;
    for (size_t i = 0; i < sequence.size(); ++i) {
      for (int k = 0; k < arkit::kNumBlendshapes; ++k) {
        ASSERT_NEAR(collector.frames[i].second.weights[k], sequence[i].weights[k], tol)
            << "frame " << i << " weight " << k;
      }
      EXPECT_NEAR(collector.frames[i].second.head_rotation[1], sequence[i].head_rotation[1], 1e-4);
    }
  }
  // Bad arguments fail with a message, not a crash.
  EXPECT_NE(test::RunCommand(tool.string() + " replay " + csv.string() +
                             " --to 127.0.0.1:9 --as smoke-signals > /dev/null 2>&1"),
            0);
  EXPECT_NE(test::RunCommand(tool.string() + " replay " + csv.string() +
                             " --to nowhere > /dev/null 2>&1"),
            0);
}

}  // namespace
}  // namespace splatcast::ingest
