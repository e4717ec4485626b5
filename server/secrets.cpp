#include "secrets.h"

#include <splatcast/auth/token.h>

#include <cstdlib>

namespace splatcast::server {
namespace {

// A key or token file named by a config key, or else by an environment variable ("" = none).
std::string KeyPath(const std::string& configured, const char* env) {
  if (!configured.empty()) return configured;
  const char* e = std::getenv(env);
  return e ? e : "";
}

Result<std::vector<uint8_t>> LoadSecret(const std::string& path, const std::string& what) {
  auto key = auth::LoadKeyFile(path);
  if (!key) return Unexpected(key.error().WithContext(what));
  if (key->size() < auth::kMinKeyBytes) {
    return Unexpected(ErrorCode::kInvalidArgument,
                      what + ": " + path + " holds " + std::to_string(key->size()) +
                          " bytes, at least " + std::to_string(auth::kMinKeyBytes) + " needed");
  }
  return key;
}

}  // namespace

Result<rooms::Secrets> LoadSecrets(const ServerConfig& c) {
  rooms::Secrets out;
  if (std::string path = KeyPath(c.admin_token_file, "SPLATCAST_ADMIN_TOKEN_FILE"); !path.empty()) {
    auto t = LoadSecret(path, "server.admin_token_file");
    if (!t) return Unexpected(t.error());
    out.admin_token.assign(t->begin(), t->end());
  }
  std::vector<uint8_t> shared;
  if (std::string path = KeyPath(c.token_key_file, "SPLATCAST_TOKEN_KEY_FILE"); !path.empty()) {
    auto k = LoadSecret(path, "server.token_key_file");
    if (!k) return Unexpected(k.error());
    shared = std::move(*k);
  }
  for (const auto& r : c.rooms) {
    out.room_tokens[r.id] = r.token;
    if (r.token_key_file.empty()) {
      if (!shared.empty()) out.room_keys[r.id] = shared;
      continue;
    }
    auto k = LoadSecret(r.token_key_file, "rooms '" + r.id + "' token_key_file");
    if (!k) return Unexpected(k.error());
    out.room_keys[r.id] = std::move(*k);
  }
  return out;
}

}  // namespace splatcast::server
