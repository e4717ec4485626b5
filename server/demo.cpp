#include "demo.h"

#include "phone_setup.h"

#include <ifaddrs.h>
#include <netinet/in.h>
#include <arpa/inet.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <splatcast/core/log.h>
#include <splatcast/flame/model.h>
#include <splatcast/synth/avatar.h>
#include <splatcast/synth/head_model.h>

namespace splatcast::server {
namespace {

constexpr int kDemoGaussians = 40000;  // enough for a 512² head, light enough for CPU rendering

std::string CacheDir(const ServerConfig& config) {
  if (!config.demo_cache_dir.empty()) return config.demo_cache_dir;
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) return std::string(x) + "/splatcast";
  if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.cache/splatcast";
  return ".splatcast-cache";
}

}  // namespace

Status PrepareDemo(ServerConfig* config) {
  namespace fs = std::filesystem;
  std::string cache = CacheDir(*config);
  bool needed = false;
  for (auto& room : config->rooms) {
    for (auto& a : room.avatars) {
      if (a.source != "avatar" || !a.avatar_dir.empty()) continue;
      a.avatar_dir = cache + "/demo_avatar";
      a.model = cache + "/demo_model.npz";
      needed = true;
    }
  }
  if (!needed) return Ok();
  std::error_code ec;
  fs::create_directories(cache, ec);
  if (ec) return Unexpected(ErrorCode::kIo, "cannot create demo cache " + cache + ": " + ec.message());
  std::string model_path = cache + "/demo_model.npz";
  std::string avatar_dir = cache + "/demo_avatar";
  if (!fs::exists(model_path)) {
    SPLATCAST_LOG_INFO("demo", "generating the procedural head into {} (first start only)", model_path);
    SPLATCAST_RETURN_IF_ERROR(synth::WriteHeadModel(model_path + ".part", synth::GenerateHeadModel()));
    fs::rename(model_path + ".part", model_path, ec);
    if (ec) return Unexpected(ErrorCode::kIo, "cannot write " + model_path + ": " + ec.message());
  }
  if (!fs::exists(fs::path(avatar_dir) / "point_cloud.ply")) {
    SPLATCAST_LOG_INFO("demo", "generating the demo Gaussian avatar into {}", avatar_dir);
    auto model = flame::LoadFlameModel(model_path);
    if (!model) return Unexpected(model.error());
    auto avatar = synth::GenerateAvatar(*model, {.num_gaussians = kDemoGaussians});
    if (!avatar) return Unexpected(avatar.error());
    SPLATCAST_RETURN_IF_ERROR(synth::WriteAvatar(avatar_dir, *avatar));
  }
  return Ok();
}

void PrintDemoBanner(const ServerConfig& config, int port, bool tls) {
  std::string scheme = tls ? "https" : "http";
  std::printf("\n  splatcast demo is running.\n\n  Open  %s://localhost:%d/  in a browser on this machine", scheme.c_str(), port);
  if (!tls) std::printf(" (WebCodecs needs localhost or HTTPS)");
  std::printf(".\n\n  Point a phone at this machine (same network), any of:\n");
  auto addrs = LanAddresses();
  std::string ip = addrs.empty() ? "<this machine's IP>" : addrs.front();
  for (const auto& l : config.listeners) {
    std::printf("    %-13s -> %s UDP port %d\n", l.protocol.c_str(), ip.c_str(), l.port);
  }
  std::printf("\n  Face Cap: Settings > OSC > host %s, port 9000. Live Link Face: add target %s:11111.\n", ip.c_str(), ip.c_str());
  std::printf("  Without a phone the demo avatar plays its idle animation.\n");
  std::printf("  Simulate a phone:  splatcast replay <recording.csv> --to 127.0.0.1:9000 --as facecap\n\n");
  std::fflush(stdout);
}

}  // namespace splatcast::server
