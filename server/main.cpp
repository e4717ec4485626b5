// splatcastd: the streaming daemon. See docs/configuration.md for every key and docs/protocol.md
// for the WebSocket protocol.
//
// Signals: SIGTERM/SIGINT drain (refuse new connections, tell clients, finish recordings, flush,
// at most server.drain_timeout_s) and exit 0; SIGHUP reloads avatars, mappers, tokens, keys and
// mocap bindings from the same configuration sources without dropping viewers.
//
// Exit codes: 0 clean shutdown (SIGINT/SIGTERM), 1 runtime failure, 2 bad command line,
// 3 invalid configuration, 4 startup failure (port in use, model or avatar missing, ...).
#include <csignal>
#include <cstdio>
#include <fstream>
#include <pthread.h>

#include <CLI/CLI.hpp>

#include <splatcast/core/log.h>

#include "config.h"
#include "daemon.h"
#include "demo.h"
#include "phone_setup.h"

namespace {

using namespace splatcast;

constexpr int kExitOk = 0;
constexpr int kExitRuntime = 1;
constexpr int kExitUsage = 2;
constexpr int kExitConfig = 3;
constexpr int kExitStartup = 4;

// What the command line says about the configuration; evaluated again on SIGHUP.
struct ConfigInputs {
  std::string config_path;
  bool demo = false;
  std::vector<std::string> overrides;
  int port = -1;
  int fps = 0;
  std::string bind, static_dir, log_level, renderer;
};

// The file (or the demo), then --set overrides, then the dedicated flags; demo assets prepared
// and the result validated. On failure *exit_code says which kind it was.
Result<server::ServerConfig> EffectiveConfig(const ConfigInputs& in, int* exit_code) {
  *exit_code = kExitConfig;
  server::ServerConfig config;
  if (!in.config_path.empty()) {
    auto loaded = server::LoadConfig(in.config_path);
    if (!loaded) return Unexpected(loaded.error());
    config = std::move(*loaded);
    if (in.demo && config.rooms.empty()) {
      auto d = server::DemoConfig();
      config.rooms = d.rooms;
      if (config.listeners.empty()) config.listeners = d.listeners;
    }
  } else {
    config = server::DemoConfig();
  }
  for (const auto& o : in.overrides) SPLATCAST_RETURN_IF_ERROR(server::ApplyOverride(&config, o));
  if (in.port >= 0) config.port = in.port;
  if (!in.bind.empty()) config.bind = in.bind;
  if (!in.static_dir.empty()) config.static_dir = in.static_dir;
  if (in.fps > 0) config.fps = in.fps;
  if (!in.log_level.empty()) config.log_level = in.log_level;
  if (!in.renderer.empty()) config.render_backend = in.renderer;
  if (in.demo) {
    if (auto st = server::PrepareDemo(&config); !st) {
      *exit_code = kExitStartup;
      return Unexpected(st.error().WithContext("demo"));
    }
  }
  SPLATCAST_RETURN_IF_ERROR(config.Validate());
  return config;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"splatcastd: animates Gaussian head avatars from phone mocap and streams H.264 over WebSocket"};
  ConfigInputs in;
  std::string ready_file;
  bool print_config = false;
  app.add_option("-c,--config", in.config_path, "YAML configuration file (docs/configuration.md)");
  app.add_flag("--demo", in.demo, "built-in demo: procedural head avatar, idle animation, all four mocap listeners");
  app.add_option("--set", in.overrides, "override a scalar key, e.g. --set render.fps=60 (repeatable)");
  app.add_option("-p,--port", in.port, "server.port");
  app.add_option("--bind", in.bind, "server.bind");
  app.add_option("--static-dir", in.static_dir, "server.static_dir");
  app.add_option("--fps", in.fps, "render.fps");
  app.add_option("--renderer", in.renderer, "render.backend: auto (OpenGL on a hardware GPU, else CPU), gl or cpu");
  app.add_option("--log-level", in.log_level, "log.level: debug, info, warn, error, off");
  app.add_option("--ready-file", ready_file, "write 'port=N' here once serving (for scripts and tests)");
  app.add_flag("--print-config", print_config, "print the effective configuration and exit");
  app.footer("Open http://localhost:8080/ (server.port) in a browser once it runs.\n" + server::DefaultPortsHelp() +
             "\nSignals: SIGTERM/SIGINT drain and exit 0; SIGHUP reloads avatars, mappers, tokens and bindings.");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int rc = app.exit(e);
    return rc == 0 ? kExitOk : kExitUsage;
  }
  if (in.config_path.empty() && !in.demo) {
    std::fprintf(stderr, "error: give --config FILE or --demo\n");
    return kExitUsage;
  }

  int config_error = kExitOk;
  auto effective = EffectiveConfig(in, &config_error);
  if (!effective) {
    std::fprintf(stderr, "error: %s\n", effective.error().ToString().c_str());
    return config_error;
  }
  server::ServerConfig config = std::move(*effective);
  if (!log::SetLevel(config.log_level)) {
    std::fprintf(stderr, "error: log.level: unknown level '%s'\n", config.log_level.c_str());
    return kExitConfig;
  }
  if (print_config) {
    std::printf("%s\n", server::Describe(config).c_str());
    return kExitOk;
  }

  // Every thread started from here on inherits the blocked set; main waits for the signals.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  std::signal(SIGPIPE, SIG_IGN);

  SPLATCAST_LOG_INFO("server", "{}", server::Describe(config));
  auto daemon = server::Daemon::Start(config, server::DaemonOptions{in.demo});
  if (!daemon) {
    SPLATCAST_LOG_ERROR("server", "startup failed: {}", daemon.error().ToString());
    return daemon.error().code == ErrorCode::kInvalidArgument ? kExitConfig : kExitStartup;
  }
  int actual_port = (*daemon)->port();
  std::string scheme = (*daemon)->tls() ? "https" : "http";
  std::string host = (config.bind == "0.0.0.0" || config.bind.empty()) ? "localhost" : config.bind;
  SPLATCAST_LOG_INFO("server", "serving on {}://{}:{}/ (WebSocket protocol splatcast.v1, /metrics, /healthz)",
                     scheme, host, actual_port);
  SPLATCAST_LOG_INFO("server", "open {}://{}:{}/ in a browser; mocap listeners (UDP):\n{}", scheme, host, actual_port,
                     config.listeners.empty() ? std::string("  none (ingest.listeners is empty)\n")
                                              : server::ListenerSummary(config));
  if (in.demo) server::PrintDemoBanner(config, actual_port, (*daemon)->tls());
  if (!ready_file.empty()) {
    std::ofstream(ready_file) << "port=" << actual_port << "\n";
  }

  int exit_code = kExitOk;
  while (true) {
    timespec timeout{0, 200'000'000};
    int sig = sigtimedwait(&signals, nullptr, &timeout);
    if (sig == SIGHUP) {
      SPLATCAST_LOG_INFO("server", "SIGHUP: reloading");
      int unused = 0;
      auto fresh = EffectiveConfig(in, &unused);
      Status st = fresh ? (*daemon)->Reload(*fresh) : Status(Unexpected(fresh.error()));
      if (!st) SPLATCAST_LOG_ERROR("server", "reload: {}", st.error().ToString());
      (*daemon)->LogStats();
      continue;
    }
    if (sig == SIGINT || sig == SIGTERM) {
      SPLATCAST_LOG_INFO("server", "signal {}: shutting down", sig);
      (*daemon)->Drain();
      break;
    }
    if ((*daemon)->Failed()) {
      exit_code = kExitRuntime;
      break;
    }
  }
  daemon->reset();
  SPLATCAST_LOG_INFO("server", "stopped");
  return exit_code;
}
