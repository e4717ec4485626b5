// A small blocking RFC 6455 WebSocket client over plain TCP, for the headless viewer, tests and
// benchmarks. It can also send deliberately broken frames (SendRaw) and stop reading (to play
// a stalled viewer). No TLS.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <splatcast/core/result.h>

namespace splatcast::client {

struct WsMessage {
  bool binary = true;
  std::vector<uint8_t> data;
};

class WebSocketClient {
 public:
  // Connects and completes the opening handshake (subprotocol "splatcast.v1" unless empty).
  // recv_buffer_bytes > 0 shrinks SO_RCVBUF (a stalled viewer then fills up quickly).
  static Result<std::unique_ptr<WebSocketClient>> Connect(const std::string& host, int port,
                                                          const std::string& path = "/",
                                                          const std::string& subprotocol = "splatcast.v1",
                                                          int timeout_ms = 3000, int recv_buffer_bytes = 0);
  ~WebSocketClient();
  WebSocketClient(const WebSocketClient&) = delete;
  WebSocketClient& operator=(const WebSocketClient&) = delete;

  Status SendBinary(std::span<const uint8_t> data);
  Status SendText(std::string_view text);
  // Bytes straight onto the socket (for hostile-input tests).
  Status SendRaw(std::span<const uint8_t> bytes);
  // Next complete data message. kUnavailable with "closed (code N: reason)" when the server
  // closed the connection, kIo on socket errors, kNotFound "timeout" when nothing arrived.
  Result<WsMessage> Receive(int timeout_ms);
  // Reads at most this many bytes a second from now on (0 = as fast as they come): a viewer
  // behind a slow link. Pair it with a small recv buffer so the kernel does not hide the limit.
  void SetReadRate(int64_t bytes_per_s) { read_rate_ = bytes_per_s; }
  bool closed() const { return closed_; }
  int close_code() const { return close_code_; }
  void Close();

 private:
  explicit WebSocketClient(int fd) : fd_(fd) {}
  Status SendFrame(int opcode, std::span<const uint8_t> data);
  Status Fill(size_t need, int64_t deadline_us);

  int fd_ = -1;
  std::vector<uint8_t> in_;  // bytes read but not yet consumed
  size_t in_pos_ = 0;
  bool closed_ = false;
  int close_code_ = 0;
  std::string close_reason_;
  int64_t read_rate_ = 0;      // bytes/s, 0 = unlimited
  double read_budget_ = 0;     // bytes that may be read now
  int64_t read_budget_us_ = 0; // when the budget was last topped up
};

}  // namespace splatcast::client
