#include "server_process.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <thread>

#include <splatcast/arkit/blendshapes.h>
#include <splatcast/arkit/orders.h>
#include <splatcast/dataset/sequence.h>
#include <splatcast/test/support.h>

namespace splatcast::test {
namespace {

int FreePort(int type) {
  int fd = ::socket(AF_INET, type, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a));
  socklen_t len = sizeof(a);
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  int port = ntohs(a.sin_port);
  ::close(fd);
  return port;
}

}  // namespace

int FreeTcpPort() { return FreePort(SOCK_STREAM); }
int FreeUdpPort() { return FreePort(SOCK_DGRAM); }

std::unique_ptr<ServerProcess> ServerProcess::Start(const std::string& yaml, const std::filesystem::path& dir,
                                                    const std::string& extra_args) {
  auto p = std::unique_ptr<ServerProcess>(new ServerProcess());
  p->dir_ = dir;
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "config.yaml") << yaml;
  std::filesystem::remove(dir / "ready");
  std::string bin = (BinaryDir() / "server" / "splatcastd").string();
  std::string cmd = "exec " + bin + " --config " + (dir / "config.yaml").string() + " --ready-file " +
                    (dir / "ready").string() + " " + extra_args + " > " + (dir / "server.log").string() + " 2>&1";
  const pid_t parent = getpid();
  pid_t pid = fork();
  if (pid == 0) {
    // A test binary that crashes or is killed by ctest's timeout takes its server with it,
    // instead of leaving a splatcastd holding ports and CPU.
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(127);
    execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  p->pid_ = pid;
  // Up to 2 minutes: a Gaussian avatar on llvmpipe in a TSan build takes most of a minute.
  for (int i = 0; i < 2400; ++i) {
    std::ifstream ready(dir / "ready");
    std::string line;
    if (ready && std::getline(ready, line) && line.rfind("port=", 0) == 0) {
      p->port_ = std::atoi(line.c_str() + 5);
      return p;
    }
    if (!p->Running()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return p;  // port_ == 0: the caller reports Log()
}

bool ServerProcess::Running() {
  if (pid_ <= 0) return false;
  int status;
  pid_t r = waitpid(pid_, &status, WNOHANG);
  if (r == pid_) {
    pid_ = -1;
    return false;
  }
  return true;
}

void ServerProcess::Signal(int signal) {
  if (pid_ > 0) kill(pid_, signal);
}

int ServerProcess::Wait(int timeout_ms) {
  if (pid_ <= 0) return -1;
  for (int waited = 0; waited <= timeout_ms; waited += 20) {
    int status;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return -1;
}

int ServerProcess::Stop(int timeout_ms) {
  if (pid_ <= 0) return -1;
  kill(pid_, SIGTERM);
  int status = Wait(timeout_ms);
  if (status >= 0) return status;
  kill(pid_, SIGKILL);
  waitpid(pid_, nullptr, 0);
  pid_ = -1;
  return -1;
}

ServerProcess::~ServerProcess() {
  if (pid_ > 0) Stop();
}

std::string ServerProcess::Log() const {
  std::ifstream in(dir_ / "server.log");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string HttpGet(int port, const std::string& path, int* status) {
  if (status) *status = 0;
  int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(uint16_t(port));
  timeval tv{3, 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0) {
    ::close(fd);
    return "";
  }
  std::string req = "GET " + path + " HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n";
  (void)!::send(fd, req.data(), req.size(), MSG_NOSIGNAL);
  std::string resp;
  char buf[16384];
  ssize_t n;
  while ((n = ::recv(fd, buf, sizeof(buf), 0)) > 0) resp.append(buf, size_t(n));
  ::close(fd);
  if (resp.size() > 12 && status) *status = std::atoi(resp.c_str() + 9);
  auto body = resp.find("\r\n\r\n");
  return body == std::string::npos ? "" : resp.substr(body + 4);
}

double MetricValue(const std::string& metrics, const std::string& series) {
  std::istringstream in(metrics);
  std::string line;
  while (std::getline(in, line)) {
    if (line.size() > series.size() && line.compare(0, series.size(), series) == 0 && line[series.size()] == ' ') {
      return std::atof(line.c_str() + series.size() + 1);
    }
  }
  return -1;
}

bool SendUdp(int port, const void* data, size_t size) {
  int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(uint16_t(port));
  ssize_t n = ::sendto(fd, data, size, 0, reinterpret_cast<sockaddr*>(&a), sizeof(a));
  ::close(fd);
  return n == ssize_t(size);
}

DiffRegion Diff(const core::Image& a, const core::Image& b, int threshold) {
  DiffRegion d;
  if (a.width != b.width || a.height != b.height || a.channels != b.channels) return d;
  double sx = 0, sy = 0;
  for (int y = 0; y < a.height; ++y) {
    const uint8_t* pa = a.Row(y);
    const uint8_t* pb = b.Row(y);
    for (int x = 0; x < a.width; ++x) {
      int s = 0;
      for (int c = 0; c < a.channels; ++c) s += std::abs(int(pa[x * a.channels + c]) - int(pb[x * a.channels + c]));
      if (s <= threshold) continue;
      ++d.changed;
      sx += x;
      sy += y;
      (x < a.width / 2 ? d.left : d.right)++;
      (y < a.height / 2 ? d.top : d.bottom)++;
    }
  }
  if (d.changed) {
    d.cx = sx / double(d.changed) / a.width;
    d.cy = sy / double(d.changed) / a.height;
  }
  return d;
}

int Canonical(const char* name) { return *arkit::IndexOf(name); }

// Face Cap's own /W index of a canonical blendshape.
int FaceCapIndex(const char* name) { return *arkit::PositionInOrder(arkit::IndexOrder::kFaceCap, Canonical(name)); }

bool HaveOscsend() { return RunCommand("command -v oscsend > /dev/null 2>&1") == 0; }

// Drives one avatar to a state: weights by name, sent the way the avatar's test says.
bool DriveMocap(const std::string& protocol, int udp_port, const std::vector<std::pair<const char*, float>>& weights,
                bool replay, const std::filesystem::path& dir) {
  if (!replay) {
    std::string port = std::to_string(udp_port);
    if (protocol == "facecap") {
      // One oscsend per /W message (each from its own socket, as liblo-tools does it).
      for (const auto& [name, value] : weights) {
        std::string cmd = "oscsend 127.0.0.1 " + port + " /W if " + std::to_string(FaceCapIndex(name)) + " " +
                          std::to_string(value);
        if (RunCommand(cmd) != 0) return false;
      }
      return true;
    }
    // VMC: every /VMC/Ext/Blend/Val of the frame from one socket (oscsendfile); the frame then
    // commits on the decoder's timeout, as for senders that never send Apply.
    auto file = dir / (protocol + "-" + std::to_string(std::rand()) + ".osc");
    {
      std::ofstream out(file);
      for (const auto& [name, value] : weights) {
        std::string cap = name;
        cap[0] = char(std::toupper(cap[0]));
        out << "00000000.00000000 /VMC/Ext/Blend/Val sf \"" << cap << "\" " << value << "\n";
      }
    }
    std::string cmd = "oscsendfile 127.0.0.1 " + port + " " + file.string();
    return RunCommand(cmd) == 0;
  }
  // A short recording of the target state, sent by `splatcast replay` as real packets.
  auto path = dir / (protocol + "-" + std::to_string(std::rand()) + ".csv");
  {
    auto w = dataset::RecordingWriter::Open(path);
    if (!w) return false;
    for (int i = 0; i < 10; ++i) {
      arkit::BlendshapeFrame f;
      f.timestamp_s = i / 30.0;
      for (const auto& [name, value] : weights) f.weights[size_t(Canonical(name))] = value;
      if (!w->Append(f)) return false;
    }
    if (!w->Close()) return false;
  }
  std::string cmd = (BinaryDir() / "tools" / "splatcast").string() + " -q replay " + path.string() + " --to 127.0.0.1:" +
                    std::to_string(udp_port) + " --as " + protocol + " > /dev/null";
  return RunCommand(cmd) == 0;
}

}  // namespace splatcast::test
