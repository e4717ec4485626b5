#include "http_static.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <system_error>
#include <utility>

namespace splatcast::transport {

namespace fs = std::filesystem;

UniqueFd& UniqueFd::operator=(UniqueFd&& other) noexcept {
  if (this != &other) {
    Reset();
    fd_ = other.Release();
  }
  return *this;
}

void UniqueFd::Reset() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

std::optional<std::string> SanitizeRequestPath(std::string_view path) {
  if (path.empty() || path.front() != '/' || path.size() > kMaxRequestPathBytes)
    return std::nullopt;
  for (char c : path) {
    auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u == 0x7f || c == '\\') return std::nullopt;
  }
  std::string relative;
  size_t pos = 1;
  while (pos <= path.size()) {
    size_t slash = path.find('/', pos);
    if (slash == std::string_view::npos) slash = path.size();
    std::string_view segment = path.substr(pos, slash - pos);
    pos = slash + 1;
    if (segment.empty()) continue;
    if (segment == "." || segment == "..") return std::nullopt;
    if (!relative.empty()) relative += '/';
    relative += segment;
  }
  return relative;
}

std::string_view ContentTypeFor(std::string_view filename) {
  static constexpr std::array<std::pair<std::string_view, std::string_view>, 18> kTypes = {{
      {"html", "text/html; charset=utf-8"},
      {"htm", "text/html; charset=utf-8"},
      {"js", "text/javascript; charset=utf-8"},
      {"mjs", "text/javascript; charset=utf-8"},
      {"css", "text/css; charset=utf-8"},
      {"json", "application/json"},
      {"map", "application/json"},
      {"txt", "text/plain; charset=utf-8"},
      {"png", "image/png"},
      {"jpg", "image/jpeg"},
      {"jpeg", "image/jpeg"},
      {"webp", "image/webp"},
      {"svg", "image/svg+xml"},
      {"ico", "image/x-icon"},
      {"wasm", "application/wasm"},
      {"woff2", "font/woff2"},
      {"webmanifest", "application/manifest+json"},
      {"xml", "application/xml"},
  }};
  size_t slash = filename.find_last_of('/');
  std::string_view base = slash == std::string_view::npos ? filename : filename.substr(slash + 1);
  size_t dot = base.find_last_of('.');
  if (dot == std::string_view::npos || dot + 1 >= base.size()) return "application/octet-stream";
  std::string ext(base.substr(dot + 1));
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  for (const auto& [e, type] : kTypes) {
    if (e == ext) return type;
  }
  return "application/octet-stream";
}

Result<StaticRoot> StaticRoot::Open(const std::string& dir) {
  std::error_code ec;
  fs::path root = fs::canonical(dir, ec);
  if (ec) return Unexpected(ErrorCode::kNotFound, "static_dir '" + dir + "': " + ec.message());
  if (!fs::is_directory(root, ec)) {
    return Unexpected(ErrorCode::kInvalidArgument, "static_dir '" + dir + "' is not a directory");
  }
  return StaticRoot(std::move(root));
}

bool StaticRoot::Contains(const fs::path& p) const {
  auto [r, q] = std::mismatch(root_.begin(), root_.end(), p.begin(), p.end());
  return r == root_.end();
}

StaticLookup StaticRoot::Lookup(const std::string& relative, StaticFile* file) const {
  // Hidden names (".git", ".env") are never served.
  std::string_view rest = relative;
  while (!rest.empty()) {
    if (rest.front() == '.') return StaticLookup::kNotFound;
    size_t slash = rest.find('/');
    if (slash == std::string_view::npos) break;
    rest.remove_prefix(slash + 1);
  }
  std::error_code ec;
  fs::path resolved = fs::canonical(relative.empty() ? root_ : root_ / relative, ec);
  if (ec) return StaticLookup::kNotFound;
  if (!Contains(resolved)) return StaticLookup::kForbidden;
  std::string name = relative;
  if (fs::is_directory(resolved, ec)) {
    resolved = fs::canonical(resolved / "index.html", ec);
    if (ec) return StaticLookup::kNotFound;
    if (!Contains(resolved)) return StaticLookup::kForbidden;
    name = "index.html";
  }
  // The canonical path has no symlink left; O_NOFOLLOW refuses one swapped in since.
  UniqueFd fd(::open(resolved.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK));
  if (!fd.valid()) return StaticLookup::kNotFound;
  struct stat st {};
  if (::fstat(fd.get(), &st) != 0 || !S_ISREG(st.st_mode)) return StaticLookup::kNotFound;
  file->fd = std::move(fd);
  file->size = static_cast<uint64_t>(st.st_size);
  file->content_type = std::string(ContentTypeFor(name));
  file->path = std::move(resolved);
  return StaticLookup::kFound;
}

}  // namespace splatcast::transport
