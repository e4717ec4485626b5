// The transport's HTTP side and its WebSocket admission checks, against a real WebSocketServer
// on a loopback port, spoken to over raw POSIX sockets (so the tests see exactly the bytes on the
// wire: keep-alive, pipelining, Content-Length).
//
// Tolerances: "fast" answers must arrive within 500 ms (lws' own timeouts, which the old static
// mount hit, are 5-10 s); every read has a 5 s deadline so a hung server fails, not hangs.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>
#include <splatcast/test/support.h>
#include <splatcast/transport/websocket_server.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "http_static.h"

namespace splatcast::transport {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr int kReadTimeoutMs = 5000;
constexpr auto kFast = std::chrono::milliseconds(500);

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// --- a tiny HTTP/1.1 client over one TCP connection ---

struct Reply {
  int status = 0;
  std::map<std::string, std::string> headers;  // names lowercased
  std::string body;
  std::string header(const std::string& name) const {
    auto it = headers.find(name);
    return it == headers.end() ? "" : it->second;
  }
};

class Conn {
 public:
  // source_ip: bind the client end to this loopback address first (e.g. "127.0.0.2").
  explicit Conn(int port, const char* source_ip = nullptr) {
    fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd_ < 0) return;
    int one = 1;
    ::setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
    if (source_ip) {
      sockaddr_in src{};
      src.sin_family = AF_INET;
      ::inet_pton(AF_INET, source_ip, &src.sin_addr);
      if (::bind(fd_, reinterpret_cast<sockaddr*>(&src), sizeof(src)) != 0) Reset();
    }
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(uint16_t(port));
    ::inet_pton(AF_INET, "127.0.0.1", &addr.sin_addr);
    if (fd_ >= 0 && ::connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) Reset();
  }
  ~Conn() { Reset(); }
  Conn(const Conn&) = delete;
  Conn& operator=(const Conn&) = delete;

  bool ok() const { return fd_ >= 0; }
  int fd() const { return fd_; }
  void Reset() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

  bool Send(std::string_view bytes) {
    while (!bytes.empty()) {
      ssize_t n = ::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL);
      if (n <= 0) return false;
      bytes.remove_prefix(size_t(n));
    }
    return true;
  }

  // Reads one response: the head, then exactly Content-Length bytes of body (none for HEAD or
  // when body is false). Bytes after it stay buffered for the next call (pipelining).
  std::optional<Reply> Read(bool body = true, std::string* error = nullptr) {
    auto fail = [&](const std::string& why) -> std::optional<Reply> {
      if (error)
        *error =
            why + " (have " + std::to_string(in_.size()) + " bytes: '" + in_.substr(0, 200) + "')";
      return std::nullopt;
    };
    auto deadline = Clock::now() + std::chrono::milliseconds(kReadTimeoutMs);
    size_t head_end;
    while ((head_end = in_.find("\r\n\r\n")) == std::string::npos) {
      if (!Fill(deadline)) return fail("no complete response head");
    }
    Reply r;
    std::istringstream head(in_.substr(0, head_end));
    std::string line;
    std::getline(head, line);
    if (line.rfind("HTTP/1.1 ", 0) != 0 && line.rfind("HTTP/1.0 ", 0) != 0)
      return fail("bad status line");
    r.status = std::atoi(line.c_str() + 9);
    while (std::getline(head, line)) {
      if (!line.empty() && line.back() == '\r') line.pop_back();
      size_t colon = line.find(':');
      if (colon == std::string::npos) continue;
      std::string name = line.substr(0, colon);
      for (char& c : name) c = char(std::tolower(static_cast<unsigned char>(c)));
      size_t v = line.find_first_not_of(' ', colon + 1);
      r.headers[name] = v == std::string::npos ? "" : line.substr(v);
    }
    in_.erase(0, head_end + 4);
    if (!body || r.status == 101) return r;
    if (!r.headers.count("content-length")) return fail("no Content-Length");
    size_t length = std::stoull(r.headers["content-length"]);
    while (in_.size() < length) {
      if (!Fill(deadline)) {
        return fail("body short: " + std::to_string(in_.size()) + " of " + std::to_string(length));
      }
    }
    r.body = in_.substr(0, length);
    in_.erase(0, length);
    return r;
  }

  // True when the server closed the connection (EOF) within timeout_ms.
  bool ClosedByPeer(int timeout_ms) {
    auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
    while (true) {
      size_t before = in_.size();
      if (!Fill(deadline)) return eof_;
      if (in_.size() == before) return eof_;
    }
  }

  // Exactly n bytes (what Read() left buffered first), or nullopt at the deadline.
  std::optional<std::string> ReadExactly(size_t n, int timeout_ms = kReadTimeoutMs) {
    auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
    while (in_.size() < n) {
      if (!Fill(deadline)) return std::nullopt;
    }
    std::string out = in_.substr(0, n);
    in_.erase(0, n);
    return out;
  }

  size_t buffered() const { return in_.size(); }

 private:
  bool Fill(Clock::time_point deadline) {
    int left =
        int(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count());
    if (left <= 0 || eof_) return false;
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, left) <= 0) return false;
    char buf[65536];
    ssize_t n = ::recv(fd_, buf, sizeof(buf), 0);
    if (n <= 0) {
      eof_ = true;
      return false;
    }
    in_.append(buf, size_t(n));
    return true;
  }

  int fd_ = -1;
  std::string in_;
  bool eof_ = false;
};

std::string Get(const std::string& path, const std::string& method = "GET") {
  return method + " " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n";
}

// A WebSocket opening handshake written by hand (so the Origin header is ours to choose).
std::string Upgrade(const std::optional<std::string>& origin) {
  std::string r =
      "GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
      "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n"
      "Sec-WebSocket-Protocol: splatcast.v1\r\n";
  if (origin) r += "Origin: " + *origin + "\r\n";
  return r + "\r\n";
}

// --- the server under test ---

class FakeHandler : public Handler {
 public:
  void OnOpen(SessionId, const std::string&) override { ++opened; }
  void OnMessage(SessionId, std::span<const uint8_t>, bool) override {}
  void OnClose(SessionId) override { ++closed; }
  void OnKeyframeNeeded(uint32_t) override {}
  std::optional<HttpResponse> OnHttpGet(const std::string& path) override {
    if (path == "/healthz") return HttpResponse{200, "text/plain; charset=utf-8", "ok\n"};
    if (path == "/metrics") {
      return HttpResponse{200, "text/plain; version=0.0.4",
                          "# TYPE splatcast_up gauge\nsplatcast_up 1\n"};
    }
    if (path == "/readyz") return HttpResponse{503, "text/plain; charset=utf-8", "draining\n"};
    return std::nullopt;
  }
  std::atomic<int> opened{0};
  std::atomic<int> closed{0};
};

void WriteFile(const fs::path& p, const std::string& content) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << content;
}

std::string BigContent(size_t n) {
  std::string s(n, '\0');
  std::mt19937 rng(1234);
  for (char& c : s) c = char(rng() & 0xff);
  return s;
}

class TransportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::ScratchDir();
    www_ = dir_ / "www";
    files_ = {
        {"index.html",
         "<!doctype html><title>splatcast test</title><script src=\"app.js\"></script>\n"},
        {"app.js", "console.log('app');\n"},
        {"mod.mjs", "export const x = 1;\n"},
        {"style.css", "body { margin: 0 }\n"},
        {"data.json", "{\"a\": 1}\n"},
        {"app.js.map", "{\"version\": 3}\n"},
        {"notes.txt", "notes\n"},
        {"icon.svg", "<svg xmlns=\"http://www.w3.org/2000/svg\"/>\n"},
        {"img.png", std::string("\x89PNG\r\n\x1a\n", 8) + "not really"},
        {"decoder.wasm", std::string("\0asm\1\0\0\0", 8)},
        {"favicon.ico", std::string("\0\0\1\0", 4)},
        {"assets/index-abc123.js", "import './chunk.js';\n"},
        {"sub/index.html", "<p>sub index</p>\n"},
        {".env", "SECRET=1\n"},
    };
    for (const auto& [name, content] : files_) WriteFile(www_ / name, content);
    WriteFile(dir_ / "outside" / "secret.txt", "top secret\n");
    fs::create_symlink("../outside/secret.txt", www_ / "leak.txt");
    fs::create_symlink("../outside", www_ / "leakdir");
    fs::create_symlink("index.html", www_ / "alias.html");  // stays inside: allowed
    options_.bind_address = "127.0.0.1";
    options_.port = 0;
    options_.static_dir = www_.string();
  }

  void TearDown() override { server_.reset(); }

  void Start() {
    auto s = WebSocketServer::Start(options_, &handler_);
    ASSERT_TRUE(s) << s.error().ToString();
    server_ = std::move(*s);
    ASSERT_GT(server_->port(), 0);
  }

  int port() const { return server_->port(); }

  // Waits (bounded) until the handler saw n opens.
  bool WaitOpened(int n) {
    auto deadline = Clock::now() + std::chrono::seconds(5);
    while (handler_.opened.load() < n && Clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return handler_.opened.load() >= n;
  }
  bool WaitClosed(int n) {
    auto deadline = Clock::now() + std::chrono::seconds(5);
    while (handler_.closed.load() < n && Clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return handler_.closed.load() >= n;
  }

  // One request on a fresh connection.
  Reply Fetch(const std::string& path, const std::string& method = "GET") {
    Conn c(port());
    EXPECT_TRUE(c.ok());
    EXPECT_TRUE(c.Send(Get(path, method)));
    std::string err;
    auto r = c.Read(method != "HEAD", &err);
    EXPECT_TRUE(r) << method << " " << path << ": " << err;
    return r.value_or(Reply{});
  }

  fs::path dir_, www_;
  std::map<std::string, std::string> files_;
  ServerOptions options_;
  FakeHandler handler_;
  std::unique_ptr<WebSocketServer> server_;
};

// --- HTTP on reused connections ---

TEST_F(TransportTest, TwoGetsOnOneKeepAliveConnectionBothGetTheirFullBodies) {
  Start();
  Conn c(port());
  ASSERT_TRUE(c.ok());
  for (const char* name : {"index.html", "app.js"}) {
    ASSERT_TRUE(c.Send(Get(std::string("/") + name)));
    std::string err;
    auto r = c.Read(true, &err);
    ASSERT_TRUE(r) << name << ": " << err;
    EXPECT_EQ(r->status, 200) << name;
    EXPECT_EQ(r->body, files_[name]) << name;
  }
}

TEST_F(TransportTest, ThreeGetsOnOneKeepAliveConnectionIncludingTheRoot) {
  Start();
  Conn c(port());
  ASSERT_TRUE(c.ok());
  const std::vector<std::pair<std::string, std::string>> requests = {
      {"/", files_["index.html"]},
      {"/style.css", files_["style.css"]},
      {"/", files_["index.html"]}};
  for (const auto& [path, expected] : requests) {
    ASSERT_TRUE(c.Send(Get(path)));
    std::string err;
    auto r = c.Read(true, &err);
    ASSERT_TRUE(r) << path << ": " << err;
    EXPECT_EQ(r->status, 200) << path;
    EXPECT_EQ(r->header("content-length"), std::to_string(expected.size())) << path;
    EXPECT_EQ(r->body, expected) << path;
  }
  // Nothing extra on the wire after the three bodies.
  EXPECT_EQ(c.buffered(), 0u);
}

TEST_F(TransportTest, PipelinedRequestsAllAnsweredInOrderWithBodies) {
  Start();
  Conn c(port());
  ASSERT_TRUE(c.ok());
  // Everything is written before anything is read.
  ASSERT_TRUE(c.Send(Get("/index.html") + Get("/healthz") + Get("/metrics") + Get("/missing.js") +
                     Get("/app.js") + Get("/readyz")));
  struct Want {
    int status;
    std::string body;
  };
  const std::vector<Want> want = {{200, files_["index.html"]},
                                  {200, "ok\n"},
                                  {200, "# TYPE splatcast_up gauge\nsplatcast_up 1\n"},
                                  {404, "not found\n"},
                                  {200, files_["app.js"]},
                                  {503, "draining\n"}};
  for (size_t i = 0; i < want.size(); ++i) {
    std::string err;
    auto r = c.Read(true, &err);
    ASSERT_TRUE(r) << "response " << i << ": " << err;
    EXPECT_EQ(r->status, want[i].status) << "response " << i;
    EXPECT_EQ(r->body, want[i].body) << "response " << i;
  }
}

TEST_F(TransportTest, PipelinedDynamicPathsBehindALargeFile) {
  const std::string big = BigContent(1 << 20);
  WriteFile(www_ / "big.bin", big);
  Start();
  Conn c(port());
  ASSERT_TRUE(c.ok());
  ASSERT_TRUE(c.Send(Get("/big.bin") + Get("/healthz") + Get("/metrics")));
  std::string err;
  auto a = c.Read(true, &err);
  ASSERT_TRUE(a) << err;
  EXPECT_TRUE(a->body == big) << "the 1 MiB body differs";
  auto b = c.Read(true, &err);
  ASSERT_TRUE(b) << err;
  EXPECT_EQ(b->body, "ok\n");
  auto m = c.Read(true, &err);
  ASSERT_TRUE(m) << err;
  EXPECT_EQ(m->status, 200);
  EXPECT_NE(m->body.find("splatcast_up 1"), std::string::npos);
}

// The next request arrives while a large body is still going out (not in the same packet).
TEST_F(TransportTest, ARequestSentWhileALargeBodyIsStillStreamingIsAnsweredAfterIt) {
  const std::string big = BigContent(4 << 20);
  WriteFile(www_ / "big.bin", big);
  Start();
  Conn c(port());
  ASSERT_TRUE(c.ok());
  ASSERT_TRUE(c.Send(Get("/big.bin")));
  std::string err;
  auto head = c.Read(false, &err);
  ASSERT_TRUE(head) << err;
  ASSERT_EQ(head->header("content-length"), std::to_string(big.size()));
  ASSERT_TRUE(c.Send(Get("/healthz")));
  // Not reading for a while: the server must neither give up nor spin.
  rusage before{}, after{};
  getrusage(RUSAGE_SELF, &before);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  getrusage(RUSAGE_SELF, &after);
  auto cpu_ms = [](const rusage& r) {
    return (r.ru_utime.tv_sec + r.ru_stime.tv_sec) * 1e3 +
           (r.ru_utime.tv_usec + r.ru_stime.tv_usec) / 1e3;
  };
  double spent = cpu_ms(after) - cpu_ms(before);
  std::printf(
      "[ timing   ] server CPU while a client with a pipelined request does not read: %.1f ms in "
      "500 ms\n",
      spent);
  EXPECT_LT(spent, 250.0) << "the service loop spins";
  auto body = c.ReadExactly(big.size(), 10000);
  ASSERT_TRUE(body) << "the 4 MiB body did not arrive";
  EXPECT_TRUE(*body == big) << "the 4 MiB body differs";
  auto next = c.Read(true, &err);
  ASSERT_TRUE(next) << err;
  EXPECT_EQ(next->status, 200);
  EXPECT_EQ(next->body, "ok\n");
}

TEST_F(TransportTest, DynamicPathsHaveNoStoreAndTheHandlersStatus) {
  Start();
  Reply r = Fetch("/readyz");
  EXPECT_EQ(r.status, 503);
  EXPECT_EQ(r.body, "draining\n");
  EXPECT_EQ(r.header("cache-control"), "no-store");
}

// --- errors answered at once ---

TEST_F(TransportTest, MissingFileIs404Fast) {
  Start();
  Conn c(port());
  ASSERT_TRUE(c.ok());
  auto t0 = Clock::now();
  ASSERT_TRUE(c.Send(Get("/no/such/file.js")));
  std::string err;
  auto r = c.Read(true, &err);
  double ms = MsSince(t0);
  ASSERT_TRUE(r) << err;
  EXPECT_EQ(r->status, 404);
  EXPECT_LT(ms, double(kFast.count()));
  std::printf("[ timing   ] 404 for a missing file in %.2f ms\n", ms);
  RecordProperty("not_found_ms", std::to_string(ms));
  // The connection stays usable.
  ASSERT_TRUE(c.Send(Get("/app.js")));
  auto ok = c.Read(true, &err);
  ASSERT_TRUE(ok) << err;
  EXPECT_EQ(ok->body, files_["app.js"]);
}

TEST_F(TransportTest, TraversalIsRefusedAndNothingOutsideIsServed) {
  Start();
  // lws collapses "/../" (also when %-encoded) before the path reaches us, so on the wire a
  // traversal ends up inside the root: whatever the status, it must never be the file outside.
  for (const char* path :
       {"/../outside/secret.txt", "/%2e%2e/outside/secret.txt", "/..%2foutside/secret.txt",
        "/sub/../../outside/secret.txt", "/%2e%2e%2f%2e%2e%2fetc/passwd", "/../etc/passwd"}) {
    auto t0 = Clock::now();
    Reply r = Fetch(path);
    std::printf("[ status   ] GET %s -> %d\n", path, r.status);
    EXPECT_TRUE(r.status == 400 || r.status == 403 || r.status == 404)
        << path << " -> " << r.status;
    EXPECT_EQ(r.body.find("top secret"), std::string::npos) << path;
    EXPECT_EQ(r.body.find("root:"), std::string::npos) << path;
    EXPECT_LT(MsSince(t0), double(kFast.count())) << path;
  }
}

TEST_F(TransportTest, MalformedPathsAre400Fast) {
  Start();
  for (const char* path : {"/a\\b.js", "/..\\..\\outside\\secret.txt", "/%5c..%5coutside", "/a%01b",
                           "/a%7fb", "index.html", "*", "http://127.0.0.1/index.html"}) {
    auto t0 = Clock::now();
    Reply r = Fetch(path);
    double ms = MsSince(t0);
    std::printf("[ status   ] GET %s -> %d in %.2f ms\n", path, r.status, ms);
    // lws itself refuses some control bytes (403) before we see them.
    EXPECT_TRUE(r.status == 400 || r.status == 403) << path << " -> " << r.status;
    EXPECT_EQ(r.body.find("top secret"), std::string::npos) << path;
    EXPECT_LT(ms, double(kFast.count())) << path;
  }
  // The backslash case reaches our check (lws leaves it alone): exactly 400.
  EXPECT_EQ(Fetch("/a\\b.js").status, 400);
  // A NUL (%00) fails lws' own URI decoder, which drops the connection without an answer: at
  // once, and nothing served.
  Conn nul(port());
  auto t0 = Clock::now();
  ASSERT_TRUE(nul.Send(Get("/a%00b")));
  std::string err;
  auto r = nul.Read(true, &err);
  if (r) {
    EXPECT_TRUE(r->status == 400 || r->status == 403) << r->status;
  } else {
    EXPECT_TRUE(nul.ClosedByPeer(500)) << err;
  }
  EXPECT_LT(MsSince(t0), double(kFast.count()));
}

TEST_F(TransportTest, SymlinksOutOfTheRootAreRefused) {
  Start();
  Reply leak = Fetch("/leak.txt");
  EXPECT_EQ(leak.status, 403);
  EXPECT_EQ(leak.body.find("top secret"), std::string::npos);
  Reply dir = Fetch("/leakdir/secret.txt");
  EXPECT_EQ(dir.status, 403);
  EXPECT_EQ(dir.body.find("top secret"), std::string::npos);
  // A symlink that stays inside is fine.
  Reply alias = Fetch("/alias.html");
  EXPECT_EQ(alias.status, 200);
  EXPECT_EQ(alias.body, files_["index.html"]);
  EXPECT_EQ(alias.header("content-type"), "text/html; charset=utf-8");
}

TEST_F(TransportTest, HiddenFilesAreNotServed) {
  Start();
  EXPECT_EQ(Fetch("/.env").status, 404);
}

TEST_F(TransportTest, OnlyGetAndHead405OtherwiseAndThatConnectionCloses) {
  Start();
  Conn c(port());
  ASSERT_TRUE(c.ok());
  ASSERT_TRUE(c.Send("POST /index.html HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 0\r\n\r\n"));
  std::string err;
  auto r = c.Read(true, &err);
  ASSERT_TRUE(r) << err;
  EXPECT_EQ(r->status, 405);
  EXPECT_EQ(r->header("allow"), "GET, HEAD");
  EXPECT_TRUE(c.ClosedByPeer(2000));
}

TEST_F(TransportTest, HeadHasTheLengthButNoBodyAndTheConnectionGoesOn) {
  Start();
  Conn c(port());
  ASSERT_TRUE(c.ok());
  ASSERT_TRUE(c.Send(Get("/app.js", "HEAD")));
  std::string err;
  auto h = c.Read(false, &err);
  ASSERT_TRUE(h) << err;
  EXPECT_EQ(h->status, 200);
  EXPECT_EQ(h->header("content-length"), std::to_string(files_["app.js"].size()));
  EXPECT_EQ(h->header("content-type"), "text/javascript; charset=utf-8");
  // Had a body been sent after the HEAD answer, it would show up in front of this one.
  ASSERT_TRUE(c.Send(Get("/style.css")));
  auto g = c.Read(true, &err);
  ASSERT_TRUE(g) << err;
  EXPECT_EQ(g->status, 200);
  EXPECT_EQ(g->body, files_["style.css"]);
}

// --- files ---

TEST_F(TransportTest, ContentTypesByExtension) {
  Start();
  const std::map<std::string, std::string> want = {
      {"/index.html", "text/html; charset=utf-8"},
      {"/", "text/html; charset=utf-8"},
      {"/app.js", "text/javascript; charset=utf-8"},
      {"/mod.mjs", "text/javascript; charset=utf-8"},
      {"/assets/index-abc123.js", "text/javascript; charset=utf-8"},
      {"/style.css", "text/css; charset=utf-8"},
      {"/data.json", "application/json"},
      {"/app.js.map", "application/json"},
      {"/notes.txt", "text/plain; charset=utf-8"},
      {"/icon.svg", "image/svg+xml"},
      {"/img.png", "image/png"},
      {"/decoder.wasm", "application/wasm"},
      {"/favicon.ico", "image/x-icon"},
  };
  Conn c(port());  // all on one connection, for good measure
  ASSERT_TRUE(c.ok());
  for (const auto& [path, type] : want) {
    ASSERT_TRUE(c.Send(Get(path)));
    std::string err;
    auto r = c.Read(true, &err);
    ASSERT_TRUE(r) << path << ": " << err;
    EXPECT_EQ(r->status, 200) << path;
    EXPECT_EQ(r->header("content-type"), type) << path;
    EXPECT_EQ(r->header("x-content-type-options"), "nosniff") << path;
  }
}

TEST_F(TransportTest, DirectoriesServeTheirIndex) {
  Start();
  for (const char* path : {"/sub", "/sub/", "/sub/index.html", "//sub//"}) {
    Reply r = Fetch(path);
    EXPECT_EQ(r.status, 200) << path;
    EXPECT_EQ(r.body, files_["sub/index.html"]) << path;
  }
  Reply q = Fetch("/app.js?v=3");  // the query is not part of the file name
  EXPECT_EQ(q.status, 200);
  EXPECT_EQ(q.body, files_["app.js"]);
}

TEST_F(TransportTest, LargeFileArrivesIntactAndDoesNotBlockOtherClients) {
  const std::string big = BigContent(5 * 1024 * 1024 + 123);
  WriteFile(www_ / "big.bin", big);
  Start();
  Conn slow(port());
  ASSERT_TRUE(slow.ok());
  ASSERT_TRUE(slow.Send(Get("/big.bin")));
  std::string err;
  // Read only the head: the server has megabytes left to send to a client that is not reading.
  auto head = slow.Read(false, &err);
  ASSERT_TRUE(head) << err;
  EXPECT_EQ(head->status, 200);
  EXPECT_EQ(head->header("content-length"), std::to_string(big.size()));
  EXPECT_EQ(head->header("content-type"), "application/octet-stream");
  // Meanwhile another client is answered at once.
  auto t0 = Clock::now();
  Reply h = Fetch("/healthz");
  EXPECT_EQ(h.body, "ok\n");
  EXPECT_LT(MsSince(t0), double(kFast.count()));
  // The whole file, byte for byte, on a fresh connection (the body is read exactly by length).
  auto t1 = Clock::now();
  Reply full = Fetch("/big.bin");
  std::printf("[ timing   ] 5 MiB file over loopback in %.1f ms\n", MsSince(t1));
  EXPECT_EQ(full.status, 200);
  ASSERT_EQ(full.body.size(), big.size());
  EXPECT_TRUE(full.body == big) << "the 5 MiB body differs";
}

TEST_F(TransportTest, PlaceholderPageWithoutIndexHtml) {
  fs::remove(www_ / "index.html");
  Start();
  Conn c(port());
  ASSERT_TRUE(c.ok());
  for (int i = 0; i < 2; ++i) {
    ASSERT_TRUE(c.Send(Get("/")));
    std::string err;
    auto r = c.Read(true, &err);
    ASSERT_TRUE(r) << err;
    EXPECT_EQ(r->status, 200);
    EXPECT_NE(r->body.find("the web client is not built"), std::string::npos);
  }
  ASSERT_TRUE(c.Send(Get("/app.js")));
  auto r = c.Read();
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 404);  // the placeholder serves no files
}

TEST_F(TransportTest, CountersCountRequestsAndErrors) {
  Start();
  Fetch("/index.html");
  Fetch("/missing");
  Fetch("/a\\b");
  ServerCounters c = server_->Counters();
  EXPECT_EQ(c.http_requests, 3u);
  EXPECT_EQ(c.http_errors, 2u);
}

// Over TLS, Chromium speaks HTTP/2 (ALPN): every request is its own lws stream. curl checks h2
// and HTTP/1.1-over-TLS keep-alive with several URLs on one connection.
TEST_F(TransportTest, OverTlsBothHttp2AndHttp11AnswerEveryRequestInFull) {
  if (test::RunCommand("command -v openssl > /dev/null && command -v curl > /dev/null") != 0) {
    GTEST_SKIP() << "needs openssl and curl";
  }
  if (test::RunCommandOutput("curl -V").find("HTTP2") == std::string::npos)
    GTEST_SKIP() << "curl without HTTP/2";
  const std::string big = BigContent(3 * 1024 * 1024 + 7);
  WriteFile(www_ / "big.bin", big);
  fs::path key = dir_ / "key.pem", cert = dir_ / "cert.pem";
  ASSERT_EQ(test::RunCommand(
                "openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=localhost -keyout " +
                key.string() + " -out " + cert.string() + " > /dev/null 2>&1"),
            0);
  options_.tls_cert_path = cert.string();
  options_.tls_key_path = key.string();
  Start();
  std::string base = "https://127.0.0.1:" + std::to_string(port());
  std::string urls;
  for (const char* path :
       {"/index.html", "/big.bin", "/healthz", "/missing.js", "/app.js", "/app.js"}) {
    urls += " -o /dev/null " + base + path;
  }
  for (const char* mode : {"--http2", "--http1.1"}) {
    int status = -1;
    std::string out = test::RunCommandOutput(
        std::string("curl -sk --max-time 20 ") + mode +
            " -w '%{http_version} %{http_code} %{size_download} %{num_connects}\\n'" + urls,
        &status);
    EXPECT_EQ(status, 0) << mode << "\n" << out;
    std::istringstream lines(out);
    std::vector<std::string> got;
    for (std::string line; std::getline(lines, line);) got.push_back(line);
    std::string v = std::string(mode) == "--http2" ? "2" : "1.1";
    const std::vector<std::string> want = {
        v + " 200 " + std::to_string(files_["index.html"].size()) + " 1",
        v + " 200 " + std::to_string(big.size()) + " 0",
        v + " 200 3 0",
        v + " 404 10 0",
        v + " 200 " + std::to_string(files_["app.js"].size()) + " 0",
        v + " 200 " + std::to_string(files_["app.js"].size()) + " 0",
    };
    EXPECT_EQ(got, want) << mode << " (version, status, bytes, new connections per URL)";
  }
}

// --- WebSocket admission ---

// Reads the handshake answer (a 101 has no body, a refusal a Content-Length one): its status,
// or -1 when none came.
int HandshakeStatus(Conn& c) {
  std::string err;
  auto r = c.Read(true, &err);
  EXPECT_TRUE(r) << err;
  return r ? r->status : -1;
}

TEST_F(TransportTest, PerIpCapRefusesTheSessionBeyondItAndFreesASlotOnClose) {
  options_.max_sessions_per_ip = 3;
  Start();
  std::vector<std::unique_ptr<Conn>> ws;
  for (int i = 0; i < 3; ++i) {
    ws.push_back(std::make_unique<Conn>(port()));
    ASSERT_TRUE(ws.back()->Send(Upgrade(std::nullopt)));
    EXPECT_EQ(HandshakeStatus(*ws.back()), 101) << "session " << i;
  }
  ASSERT_TRUE(WaitOpened(3));
  Conn extra(port());
  ASSERT_TRUE(extra.Send(Upgrade(std::nullopt)));
  EXPECT_EQ(HandshakeStatus(extra), 429);
  EXPECT_EQ(server_->Counters().sessions_rejected_per_ip, 1u);
  EXPECT_EQ(server_->Counters().sessions_open, 3u);
  // Another address is not affected by this one's cap.
  Conn other(port(), "127.0.0.2");
  ASSERT_TRUE(other.ok());
  ASSERT_TRUE(other.Send(Upgrade(std::nullopt)));
  EXPECT_EQ(HandshakeStatus(other), 101);
  ASSERT_TRUE(WaitOpened(4));
  // Closing one frees its slot.
  ws[0]->Reset();
  ASSERT_TRUE(WaitClosed(1));
  Conn again(port());
  ASSERT_TRUE(again.Send(Upgrade(std::nullopt)));
  EXPECT_EQ(HandshakeStatus(again), 101);
  EXPECT_EQ(server_->Counters().sessions_rejected_per_ip, 1u);
}

TEST_F(TransportTest, PerIpCapZeroMeansNoCap) {
  options_.max_sessions_per_ip = 0;
  Start();
  std::vector<std::unique_ptr<Conn>> ws;
  for (int i = 0; i < 5; ++i) {
    ws.push_back(std::make_unique<Conn>(port()));
    ASSERT_TRUE(ws.back()->Send(Upgrade(std::nullopt)));
    EXPECT_EQ(HandshakeStatus(*ws.back()), 101) << "session " << i;
  }
  EXPECT_EQ(server_->Counters().sessions_rejected_per_ip, 0u);
}

TEST_F(TransportTest, AllowedOriginsAcceptOnlyAnExactMatchOrNoOrigin) {
  options_.allowed_origins = {"https://meet.example.com", "http://localhost:5173"};
  Start();
  struct Case {
    std::optional<std::string> origin;
    int status;
  };
  const std::vector<Case> cases = {
      {"https://meet.example.com", 101},
      {"http://localhost:5173", 101},
      {std::nullopt, 101},  // not a browser
      {"https://evil.example.com", 403},
      {"https://meet.example.com.evil.com", 403},
      {"http://meet.example.com", 403},  // another scheme is another origin
      {"https://meet.example.com/", 403},
      {"null", 403},
  };
  std::vector<std::unique_ptr<Conn>> open;
  int refused = 0;
  for (const Case& k : cases) {
    open.push_back(std::make_unique<Conn>(port()));
    ASSERT_TRUE(open.back()->Send(Upgrade(k.origin)));
    EXPECT_EQ(HandshakeStatus(*open.back()), k.status) << k.origin.value_or("(none)");
    if (k.status != 101) ++refused;
  }
  EXPECT_EQ(server_->Counters().sessions_rejected_origin, uint64_t(refused));
  EXPECT_EQ(server_->Counters().sessions_rejected_per_ip, 0u);
}

TEST_F(TransportTest, ARefusedUpgradeGetsACompleteAnswerThenTheConnectionCloses) {
  options_.allowed_origins = {"https://meet.example.com"};
  Start();
  Conn c(port());
  ASSERT_TRUE(c.Send(Upgrade(std::string("https://evil.example.com"))));
  std::string err;
  auto r = c.Read(true, &err);
  ASSERT_TRUE(r) << err;
  EXPECT_EQ(r->status, 403);
  EXPECT_EQ(r->body, "origin not allowed\n");
  EXPECT_EQ(r->header("connection"), "close");
  EXPECT_TRUE(c.ClosedByPeer(2000));
  EXPECT_EQ(server_->Counters().sessions_open, 0u);
}

TEST_F(TransportTest, RefusalsAreLoggedAsAnAggregateNotOneLinePerConnection) {
  auto stream = std::make_shared<std::ostringstream>();
  auto sink = std::make_shared<spdlog::sinks::ostream_sink_mt>(*stream);
  auto logger = spdlog::default_logger();
  logger->sinks().push_back(sink);
  options_.allowed_origins = {"https://meet.example.com"};
  Start();
  constexpr int kRefused = 25;
  for (int i = 0; i < kRefused; ++i) {
    Conn c(port());
    ASSERT_TRUE(c.Send(Upgrade(std::string("https://evil.example.com"))));
    EXPECT_EQ(HandshakeStatus(c), 403);
  }
  EXPECT_EQ(server_->Counters().sessions_rejected_origin, uint64_t(kRefused));
  server_.reset();  // no more logging from the service thread
  logger->sinks().pop_back();
  std::string text = stream->str();
  int lines = 0;
  for (size_t pos = 0; (pos = text.find("refused", pos)) != std::string::npos; ++pos) ++lines;
  // The first refusal is reported at once; the other 24 wait for the 10 s period.
  EXPECT_GE(lines, 1) << text;
  EXPECT_LE(lines, 2) << text;
  EXPECT_NE(text.find("evil.example.com"), std::string::npos) << text;
}

// --- options ---

TEST(TransportServerOptionsTest, ValidateChecksTheNewFields) {
  ServerOptions o;
  EXPECT_EQ(o.max_sessions_per_ip, 200);
  EXPECT_TRUE(o.allowed_origins.empty());
  EXPECT_TRUE(o.Validate());
  o.max_sessions_per_ip = -1;
  EXPECT_FALSE(o.Validate());
  o.max_sessions_per_ip = 0;
  EXPECT_TRUE(o.Validate());
  for (const char* good :
       {"https://meet.example.com", "http://localhost:5173", "http://127.0.0.1:8080"}) {
    o.allowed_origins = {good};
    EXPECT_TRUE(o.Validate()) << good;
  }
  for (const char* bad : {"", "meet.example.com", "https://", "https://meet.example.com/",
                          "ftp://x", "https://a b", "https://x/path", "*"}) {
    o.allowed_origins = {bad};
    EXPECT_FALSE(o.Validate()) << bad;
  }
}

// --- the path and file checks themselves (what lws does not already collapse) ---

TEST(TransportSanitizeRequestPathTest, AcceptsPlainPaths) {
  EXPECT_EQ(SanitizeRequestPath("/"), "");
  EXPECT_EQ(SanitizeRequestPath("/index.html"), "index.html");
  EXPECT_EQ(SanitizeRequestPath("/assets/app.js"), "assets/app.js");
  EXPECT_EQ(SanitizeRequestPath("//assets//app.js"), "assets/app.js");
  EXPECT_EQ(SanitizeRequestPath("/sub/"), "sub");
  EXPECT_EQ(SanitizeRequestPath("/a..b/c...d"), "a..b/c...d");  // dots inside a name are fine
}

TEST(TransportSanitizeRequestPathTest, RefusesTraversalAndOddBytes) {
  for (std::string_view bad : {"", "index.html", "../etc/passwd", "/../etc/passwd", "/a/../../b",
                               "/a/..", "/./a", "/a/./b", "/a\\b", "/..\\x", "http://host/a"}) {
    EXPECT_FALSE(SanitizeRequestPath(bad)) << bad;
  }
  EXPECT_FALSE(SanitizeRequestPath(std::string_view("/a\0b", 4)));
  EXPECT_FALSE(
      SanitizeRequestPath("/a\x01"
                          "b"));
  EXPECT_FALSE(SanitizeRequestPath("/a\x7f"));
  EXPECT_FALSE(SanitizeRequestPath("/" + std::string(kMaxRequestPathBytes, 'a')));
}

TEST(TransportContentTypeForTest, KnownAndUnknownExtensions) {
  EXPECT_EQ(ContentTypeFor("index.HTML"), "text/html; charset=utf-8");
  EXPECT_EQ(ContentTypeFor("a/b/worker-x1.js"), "text/javascript; charset=utf-8");
  EXPECT_EQ(ContentTypeFor("x.wasm"), "application/wasm");
  EXPECT_EQ(ContentTypeFor("noext"), "application/octet-stream");
  EXPECT_EQ(ContentTypeFor("dir.d/noext"), "application/octet-stream");
  EXPECT_EQ(ContentTypeFor("trailingdot."), "application/octet-stream");
}

TEST(TransportStaticRootTest, ContainsIsPerPathComponent) {
  fs::path dir = test::ScratchDir();
  fs::create_directories(dir / "www");
  auto root = StaticRoot::Open((dir / "www").string());
  ASSERT_TRUE(root);
  EXPECT_TRUE(root->Contains(root->path()));
  EXPECT_TRUE(root->Contains(root->path() / "a" / "b"));
  // "/x/www-other" shares a string prefix with "/x/www" but is outside it.
  EXPECT_FALSE(root->Contains(root->path().parent_path() / "www-other" / "a"));
  EXPECT_FALSE(root->Contains(root->path().parent_path()));
  EXPECT_FALSE(StaticRoot::Open((dir / "missing").string()));
}

}  // namespace
}  // namespace splatcast::transport
