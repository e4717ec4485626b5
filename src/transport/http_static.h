// Static files for the HTTP side of the server (private to the transport module; no lws here).
//
// Request paths arrive from lws already %-decoded and with "/./", "//" and "/../" collapsed, but
// they are still untrusted bytes: SanitizeRequestPath refuses anything that is not a plain
// absolute path, and StaticRoot::Lookup resolves symlinks and refuses whatever ends up outside
// the root. Neither throws.
#pragma once

#include <splatcast/core/result.h>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

namespace splatcast::transport {

// An owned file descriptor (closed by the destructor).
class UniqueFd {
 public:
  UniqueFd() = default;
  explicit UniqueFd(int fd) : fd_(fd) {}
  UniqueFd(UniqueFd&& other) noexcept : fd_(other.Release()) {}
  UniqueFd& operator=(UniqueFd&& other) noexcept;
  UniqueFd(const UniqueFd&) = delete;
  UniqueFd& operator=(const UniqueFd&) = delete;
  ~UniqueFd() { Reset(); }

  int get() const { return fd_; }
  bool valid() const { return fd_ >= 0; }
  int Release() {
    int fd = fd_;
    fd_ = -1;
    return fd;
  }
  void Reset();

 private:
  int fd_ = -1;
};

// The longest request path accepted (longer ones are malformed).
inline constexpr size_t kMaxRequestPathBytes = 2048;

// A request path as lws hands it over (decoded, without the query). It must start with '/' and
// hold no NUL, control byte, DEL or backslash, and no "." or ".." segment. Returns the path
// relative to the root without the leading '/' and with empty segments dropped ("" for "/"), or
// nullopt when it is malformed (answer 400).
std::optional<std::string> SanitizeRequestPath(std::string_view path);

// The Content-Type for a file name, by its extension (case-insensitive); text types carry
// "; charset=utf-8". Unknown extensions are application/octet-stream.
std::string_view ContentTypeFor(std::string_view filename);

struct StaticFile {
  UniqueFd fd;
  uint64_t size = 0;
  std::string content_type;
  std::filesystem::path path;  // canonical
};

enum class StaticLookup {
  kFound,
  kNotFound,   // missing, not a regular file, a hidden (dot) name, or unreadable
  kForbidden,  // resolves (through a symlink) to something outside the root
};

class StaticRoot {
 public:
  // `dir` must be an existing directory; it is canonicalised once here.
  static Result<StaticRoot> Open(const std::string& dir);

  const std::filesystem::path& path() const { return root_; }

  // `relative` comes from SanitizeRequestPath. A directory (the root too) serves its
  // index.html. On kFound, *file holds the open file.
  StaticLookup Lookup(const std::string& relative, StaticFile* file) const;

  // Whether the canonical path `p` is the root or below it.
  bool Contains(const std::filesystem::path& p) const;

 private:
  explicit StaticRoot(std::filesystem::path root) : root_(std::move(root)) {}
  std::filesystem::path root_;
};

}  // namespace splatcast::transport
