// The admin token and the rooms' join secrets, read from files named by the configuration (or
// the environment): at start and on every SIGHUP.
#pragma once

#include <splatcast/core/result.h>
#include <splatcast/rooms/room_model.h>

#include "config.h"

namespace splatcast::server {

Result<rooms::Secrets> LoadSecrets(const ServerConfig& config);

}  // namespace splatcast::server
