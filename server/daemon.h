// The splatcastd composition root: builds ingest, one pipeline per avatar, the WebSocket server
// and the rooms, and routes between them. Rooms, sessions and the protocol live here; the
// modules below only see plain structs and interfaces.
#pragma once

#include <memory>
#include <string>

#include <splatcast/core/result.h>

#include "config.h"

namespace splatcast::server {

struct DaemonOptions {
  bool demo = false;  // fall back to the synthetic source if the avatar cannot be built
};

class Daemon {
 public:
  static Result<std::unique_ptr<Daemon>> Start(const ServerConfig& config, const DaemonOptions& options);
  virtual ~Daemon() = default;  // ordered shutdown: ingest, replays, pipelines, transport
  virtual int port() const = 0;
  virtual bool tls() const = 0;
  virtual void LogStats() = 0;
  // SIGTERM: stop accepting, tell clients, finish recordings, wait for queues to flush, at most
  // server.drain_timeout_s. Returns true when every client was gone before the deadline.
  virtual bool Drain() = 0;
  // SIGHUP: rebuilds every Gaussian avatar's source (avatar files, FLAME model, mapper) and
  // applies new tokens, keys and mocap bindings from `fresh`, without dropping viewers. Changes
  // that need a restart (rooms, avatars, ports, sizes) are logged and left as they were.
  virtual Status Reload(const ServerConfig& fresh) = 0;
  // Set when a component failed at run time (the main loop exits with the runtime code).
  virtual bool Failed() const = 0;
};

}  // namespace splatcast::server
