// Test helpers: run splatcastd as a real process on 127.0.0.1 with free ports, fetch HTTP, send
// UDP, and compare decoded frames region by region.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <splatcast/core/image.h>

namespace splatcast::test {

int FreeTcpPort();
int FreeUdpPort();

class ServerProcess {
 public:
  // Writes `yaml` to dir/config.yaml, starts splatcastd, waits until it serves (or fails).
  static std::unique_ptr<ServerProcess> Start(const std::string& yaml, const std::filesystem::path& dir,
                                              const std::string& extra_args = "");
  ~ServerProcess();
  // SIGTERM, then the exit status (or -1 when it had to be killed after `timeout_ms`).
  int Stop(int timeout_ms = 5000);
  void Signal(int signal);
  // Waits for the process to exit; its exit status, or -1 if it still runs after `timeout_ms`.
  int Wait(int timeout_ms);
  bool Running();
  int port() const { return port_; }
  std::string Log() const;

 private:
  pid_t pid_ = -1;
  int port_ = 0;
  std::filesystem::path dir_;
};

// GET over plain HTTP/1.0; returns the body, or "" with *status = 0 on connection failure.
std::string HttpGet(int port, const std::string& path, int* status = nullptr);
// The value of a Prometheus sample line `name{labels}` (exact text before the value), or -1.
double MetricValue(const std::string& metrics, const std::string& series);
// Sends one UDP datagram to 127.0.0.1:port.
bool SendUdp(int port, const void* data, size_t size);

// The canonical ARKit index of a blendshape name, and its position in Face Cap's /W order.
int Canonical(const char* name);
int FaceCapIndex(const char* name);
bool HaveOscsend();  // liblo-tools installed

// Drives the avatar behind a mocap listener to a state (weights by ARKit name), as a phone would:
// `replay` sends a short recording with `splatcast replay --as protocol`; otherwise liblo's
// oscsend (facecap) or oscsendfile (vmc) sends real OSC. Scratch files go to `dir`.
bool DriveMocap(const std::string& protocol, int udp_port, const std::vector<std::pair<const char*, float>>& weights,
                bool replay, const std::filesystem::path& dir);

struct DiffRegion {
  int64_t changed = 0;   // pixels whose RGB sum differs by more than the threshold
  double cx = 0, cy = 0; // centroid of the changed pixels, in [0, 1] image coordinates
  int64_t left = 0, right = 0, top = 0, bottom = 0;  // changed pixels per image half
};
DiffRegion Diff(const core::Image& a, const core::Image& b, int threshold = 60);

}  // namespace splatcast::test
