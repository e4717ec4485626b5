#include <splatcast/client/websocket_client.h>

#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <random>

namespace splatcast::client {
namespace {

int64_t NowUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::string Base64(const uint8_t* p, size_t n) {
  static const char kTable[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < n; i += 3) {
    uint32_t v = uint32_t(p[i]) << 16 | (i + 1 < n ? uint32_t(p[i + 1]) << 8 : 0) | (i + 2 < n ? p[i + 2] : 0);
    out += kTable[(v >> 18) & 63];
    out += kTable[(v >> 12) & 63];
    out += i + 1 < n ? kTable[(v >> 6) & 63] : '=';
    out += i + 2 < n ? kTable[v & 63] : '=';
  }
  return out;
}

Status WriteAll(int fd, const uint8_t* p, size_t n) {
  while (n) {
    ssize_t w = ::send(fd, p, n, MSG_NOSIGNAL);
    if (w < 0) {
      if (errno == EINTR) continue;
      return Unexpected(ErrorCode::kIo, std::string("websocket: send: ") + std::strerror(errno));
    }
    p += w;
    n -= size_t(w);
  }
  return Ok();
}

std::mt19937& Rng() {
  thread_local std::mt19937 rng(std::random_device{}());
  return rng;
}

}  // namespace

Result<std::unique_ptr<WebSocketClient>> WebSocketClient::Connect(const std::string& host, int port,
                                                                  const std::string& path,
                                                                  const std::string& subprotocol,
                                                                  int timeout_ms, int recv_buffer_bytes) {
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  std::string port_str = std::to_string(port);
  if (int rc = getaddrinfo(host.c_str(), port_str.c_str(), &hints, &res); rc != 0 || !res) {
    return Unexpected(ErrorCode::kNotFound, "websocket: cannot resolve '" + host + "': " + gai_strerror(rc));
  }
  int fd = ::socket(res->ai_family, SOCK_STREAM, 0);
  if (fd < 0) {
    freeaddrinfo(res);
    return Unexpected(ErrorCode::kIo, std::string("websocket: socket: ") + std::strerror(errno));
  }
  if (recv_buffer_bytes > 0) setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &recv_buffer_bytes, sizeof(int));
  int one = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
  timeval tv{timeout_ms / 1000, (timeout_ms % 1000) * 1000};
  setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof(tv));
  int rc = ::connect(fd, res->ai_addr, res->ai_addrlen);
  freeaddrinfo(res);
  std::unique_ptr<WebSocketClient> ws(new WebSocketClient(fd));
  if (rc != 0) {
    return Unexpected(ErrorCode::kUnavailable, "websocket: connect " + host + ":" + port_str + ": " +
                                                   std::strerror(errno));
  }
  uint8_t key[16];
  for (auto& b : key) b = uint8_t(Rng()());
  std::string req = "GET " + path + " HTTP/1.1\r\nHost: " + host + ":" + port_str +
                    "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: " + Base64(key, 16) +
                    "\r\nSec-WebSocket-Version: 13\r\n";
  if (!subprotocol.empty()) req += "Sec-WebSocket-Protocol: " + subprotocol + "\r\n";
  req += "\r\n";
  SPLATCAST_RETURN_IF_ERROR(WriteAll(fd, reinterpret_cast<const uint8_t*>(req.data()), req.size()));
  int64_t deadline = NowUs() + int64_t(timeout_ms) * 1000;
  // Read the response header byte-wise up to the blank line; frames may follow right after.
  std::string header;
  while (header.size() < 8192 && header.find("\r\n\r\n") == std::string::npos) {
    SPLATCAST_RETURN_IF_ERROR(ws->Fill(1, deadline));
    header += char(ws->in_[ws->in_pos_++]);
  }
  if (header.compare(0, 12, "HTTP/1.1 101") != 0) {
    return Unexpected(ErrorCode::kUnavailable,
                      "websocket: handshake refused: " + header.substr(0, header.find("\r\n")));
  }
  return ws;
}

WebSocketClient::~WebSocketClient() {
  if (fd_ >= 0) ::close(fd_);
}

void WebSocketClient::Close() {
  if (fd_ < 0) return;
  if (!closed_) {
    const uint8_t code[2] = {0x03, 0xE8};
    (void)SendFrame(0x8, code);
  }
  ::shutdown(fd_, SHUT_RDWR);
  ::close(fd_);
  fd_ = -1;
  closed_ = true;
}

Status WebSocketClient::SendRaw(std::span<const uint8_t> bytes) {
  if (fd_ < 0) return Unexpected(ErrorCode::kIo, "websocket: not connected");
  return WriteAll(fd_, bytes.data(), bytes.size());
}

Status WebSocketClient::SendFrame(int opcode, std::span<const uint8_t> data) {
  std::vector<uint8_t> f;
  f.reserve(data.size() + 14);
  f.push_back(uint8_t(0x80 | opcode));
  size_t n = data.size();
  if (n < 126) {
    f.push_back(uint8_t(0x80 | n));
  } else if (n < 65536) {
    f.push_back(0x80 | 126);
    f.push_back(uint8_t(n >> 8));
    f.push_back(uint8_t(n));
  } else {
    f.push_back(0x80 | 127);
    for (int i = 7; i >= 0; --i) f.push_back(uint8_t(uint64_t(n) >> (8 * i)));
  }
  uint8_t mask[4];
  for (auto& b : mask) b = uint8_t(Rng()());
  f.insert(f.end(), mask, mask + 4);
  for (size_t i = 0; i < n; ++i) f.push_back(data[i] ^ mask[i & 3]);
  return SendRaw(f);
}

Status WebSocketClient::SendBinary(std::span<const uint8_t> data) { return SendFrame(0x2, data); }
Status WebSocketClient::SendText(std::string_view text) {
  return SendFrame(0x1, std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(text.data()), text.size()));
}

Status WebSocketClient::Fill(size_t need, int64_t deadline_us) {
  if (in_pos_ > 0 && in_pos_ == in_.size()) {
    in_.clear();
    in_pos_ = 0;
  }
  while (in_.size() - in_pos_ < need) {
    if (fd_ < 0) return Unexpected(ErrorCode::kIo, "websocket: not connected");
    int64_t left_ms = (deadline_us - NowUs()) / 1000;
    if (left_ms < 0) return Unexpected(ErrorCode::kNotFound, "timeout");
    pollfd p{fd_, POLLIN, 0};
    int rc = ::poll(&p, 1, int(std::min<int64_t>(left_ms, 1000)));
    if (rc < 0 && errno != EINTR) return Unexpected(ErrorCode::kIo, std::string("websocket: poll: ") + std::strerror(errno));
    if (rc <= 0) continue;
    uint8_t buf[65536];
    size_t want = sizeof(buf);
    if (read_rate_ > 0) {  // a token bucket of bytes, 50 ms deep
      const int64_t now = NowUs();
      if (read_budget_us_ == 0) read_budget_us_ = now;
      read_budget_ = std::min(double(read_rate_) / 20, read_budget_ + double(now - read_budget_us_) * 1e-6 * double(read_rate_));
      read_budget_us_ = now;
      if (read_budget_ < 1) {
        ::usleep(useconds_t(std::max(1000.0, (1 - read_budget_) * 1e6 / double(read_rate_))));
        continue;
      }
      want = std::min(want, size_t(read_budget_));
    }
    ssize_t r = ::recv(fd_, buf, want, 0);
    if (r > 0 && read_rate_ > 0) read_budget_ -= double(r);
    if (r == 0) {
      closed_ = true;
      return Unexpected(ErrorCode::kUnavailable, "closed (connection reset, code " + std::to_string(close_code_) + ")");
    }
    if (r < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      closed_ = true;
      return Unexpected(ErrorCode::kIo, std::string("websocket: recv: ") + std::strerror(errno));
    }
    in_.insert(in_.end(), buf, buf + r);
  }
  return Ok();
}

Result<WsMessage> WebSocketClient::Receive(int timeout_ms) {
  int64_t deadline = NowUs() + int64_t(timeout_ms) * 1000;
  WsMessage msg;
  bool started = false;
  while (true) {
    if (closed_) {
      return Unexpected(ErrorCode::kUnavailable,
                        "closed (code " + std::to_string(close_code_) + ": " + close_reason_ + ")");
    }
    SPLATCAST_RETURN_IF_ERROR(Fill(2, deadline));
    const uint8_t* h = in_.data() + in_pos_;
    bool fin = h[0] & 0x80;
    int opcode = h[0] & 0x0f;
    bool masked = h[1] & 0x80;
    uint64_t len = h[1] & 0x7f;
    size_t hl = 2 + (len == 126 ? 2 : len == 127 ? 8 : 0) + (masked ? 4 : 0);
    SPLATCAST_RETURN_IF_ERROR(Fill(hl, deadline));
    h = in_.data() + in_pos_;
    if (len == 126) {
      len = uint64_t(h[2]) << 8 | h[3];
    } else if (len == 127) {
      len = 0;
      for (int i = 0; i < 8; ++i) len = len << 8 | h[2 + i];
    }
    if (len > (256u << 20)) return Unexpected(ErrorCode::kParse, "websocket: frame over 256 MiB");
    SPLATCAST_RETURN_IF_ERROR(Fill(hl + len, deadline));
    h = in_.data() + in_pos_;
    std::vector<uint8_t> payload(h + hl, h + hl + len);
    if (masked) {
      for (size_t i = 0; i < payload.size(); ++i) payload[i] ^= h[hl - 4 + (i & 3)];
    }
    in_pos_ += hl + len;
    if (opcode == 0x8) {
      closed_ = true;
      close_code_ = payload.size() >= 2 ? (payload[0] << 8 | payload[1]) : 1005;
      close_reason_ = payload.size() > 2 ? std::string(payload.begin() + 2, payload.end()) : "";
      continue;
    }
    if (opcode == 0x9) {
      SPLATCAST_RETURN_IF_ERROR(SendFrame(0xA, payload));
      continue;
    }
    if (opcode == 0xA) continue;
    if (opcode == 0x1 || opcode == 0x2) {
      started = true;
      msg.binary = opcode == 0x2;
      msg.data = std::move(payload);
    } else if (opcode == 0x0 && started) {
      msg.data.insert(msg.data.end(), payload.begin(), payload.end());
    } else {
      return Unexpected(ErrorCode::kParse, "websocket: unexpected opcode " + std::to_string(opcode));
    }
    if (fin) return msg;
  }
}

}  // namespace splatcast::client
