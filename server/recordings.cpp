#include "recordings.h"

#include <fmt/format.h>
#include <splatcast/core/log.h>
#include <splatcast/core/text.h>

#include <algorithm>
#include <chrono>
#include <ctime>

namespace splatcast::server {
namespace fs = std::filesystem;

namespace {
int64_t NowUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}
}  // namespace

struct Recordings::Avatar {
  std::string id;
  std::shared_ptr<Mailbox> mailbox;
  std::atomic<int64_t> last_phone_us{0};
  std::mutex mutex;  // recorder, replay, idle
  std::optional<dataset::RecordingWriter> recorder;
  int64_t last_flush_us = 0;
  std::unique_ptr<Replayer> replay;
  std::unique_ptr<Replayer> idle;
  bool loading = false;  // a replay of it waits for the loader
};

Recordings::Recordings(RecordingOptions options) : options_(std::move(options)) {
  loader_ = std::thread([this] { LoaderLoop(); });
}

Recordings::~Recordings() {
  Shutdown();
  for (auto& [id, a] : avatars_) {
    std::lock_guard lock(a->mutex);
    if (a->recorder) (void)a->recorder->Close();
  }
}

void Recordings::Shutdown() {
  {
    std::lock_guard lock(load_mutex_);
    stop_loader_ = true;
  }
  load_cv_.notify_all();
  if (loader_.joinable()) loader_.join();
  for (auto& [id, a] : avatars_) {
    std::unique_ptr<Replayer> replay, idle;  // joined outside the lock: the idle one takes it
    std::lock_guard lock(a->mutex);
    replay = std::move(a->replay);
    idle = std::move(a->idle);
  }
}

void Recordings::AddAvatar(const std::string& id, std::shared_ptr<Mailbox> mailbox) {
  auto a = std::make_unique<Avatar>();
  a->id = id;
  a->mailbox = std::move(mailbox);
  avatars_[id] = std::move(a);
}

Recordings::Avatar* Recordings::Find(const std::string& id) {
  auto it = avatars_.find(id);
  return it == avatars_.end() ? nullptr : it->second.get();
}

bool Recordings::PhoneLive(const Avatar& a) const {
  int64_t t = a.last_phone_us.load();
  return t > 0 && NowUs() - t < 1'000'000;
}

Recordings::Driver Recordings::DriverOf(const std::string& id, int64_t now_us,
                                       int64_t phone_window_us) {
  Avatar* a = Find(id);
  if (!a) return Driver::kNone;
  int64_t t = a->last_phone_us.load();
  if (t > 0 && now_us - t < phone_window_us) return Driver::kPhone;
  std::lock_guard lock(a->mutex);
  if (a->loading || (a->replay && !a->replay->finished())) return Driver::kReplay;
  if (a->idle && !a->idle->finished()) return Driver::kIdle;
  return Driver::kNone;
}

int64_t Recordings::LastPhoneFrameUs(const std::string& id) {
  Avatar* a = Find(id);
  return a ? a->last_phone_us.load() : 0;
}

Status Recordings::StartIdle(const std::string& id, const std::string& spec) {
  Avatar* a = Find(id);
  if (!a) return Unexpected(ErrorCode::kNotFound, "no avatar '" + id + "'");
  std::vector<arkit::BlendshapeFrame> frames;
  if (spec == "builtin") {
    frames = IdleSequence();
  } else {
    auto seq = dataset::ReadSequence(spec);
    if (!seq) return Unexpected(seq.error().WithContext("avatar '" + id + "' idle"));
    frames = std::move(*seq);
  }
  std::lock_guard lock(a->mutex);
  a->idle = std::make_unique<Replayer>("idle", std::move(frames), true, a->mailbox, [this, a] {
    std::lock_guard inner(a->mutex);  // a live phone or an explicit replay wins
    return PhoneLive(*a) || (a->replay && !a->replay->finished());
  });
  return Ok();
}

void Recordings::OnPhoneFrame(const std::string& id, const arkit::BlendshapeFrame& frame,
                              int64_t now_us) {
  Avatar* a = Find(id);
  if (!a) return;
  a->last_phone_us.store(now_us);
  std::lock_guard lock(a->mutex);
  if (!a->recorder) return;
  if (auto st = a->recorder->Append(frame); !st) {
    SPLATCAST_LOG_ERROR("server", "recording '{}' stopped: {}", id, st.error().ToString());
    a->recorder.reset();
  }
}

// ------------------------------------------------------------------ recording

std::string Recordings::QuotaRefusal() {
  std::vector<fs::path> active;
  for (auto& [id, a] : avatars_) {
    std::lock_guard lock(a->mutex);
    if (a->recorder) active.push_back(a->recorder->path());
  }
  std::error_code ec;
  int64_t files = 0, other = 0;
  for (fs::directory_iterator it(options_.dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (!it->is_regular_file(ec)) continue;
    ++files;
    if (std::find(active.begin(), active.end(), it->path()) == active.end())
      other += int64_t(it->file_size(ec));
  }
  if (ec) return "cannot list " + options_.dir.string() + ": " + ec.message();
  other_bytes_.store(other);
  if (files >= options_.max_files) {
    return "recording.max_files reached (" + std::to_string(files) + " files in " +
           options_.dir.string() + ")";
  }
  if (other >= options_.max_bytes) {
    return fmt::format("recording.max_mb reached ({:.1f} MB in {})", double(other) / 1e6,
                       options_.dir.string());
  }
  return "";
}

Result<std::string> Recordings::StartRecording(const std::string& id) {
  if (!options_.enabled)
    return Unexpected(ErrorCode::kUnavailable, "recording is disabled (recording.enabled)");
  if (refuse_new_.load()) return Unexpected(ErrorCode::kUnavailable, "the server is shutting down");
  Avatar* a = Find(id);
  if (!a) return Unexpected(ErrorCode::kNotFound, "no avatar '" + id + "'");
  {
    std::lock_guard lock(a->mutex);
    if (a->recorder) return a->recorder->path().string();
  }
  std::error_code ec;
  fs::create_directories(options_.dir, ec);
  if (std::string quota = QuotaRefusal(); !quota.empty())
    return Unexpected(ErrorCode::kUnavailable, quota);
  char stamp[32];
  std::time_t now = std::time(nullptr);
  std::tm tm{};
  localtime_r(&now, &tm);
  std::strftime(stamp, sizeof(stamp), "%Y%m%d-%H%M%S", &tm);
  // Avatar ids are checked by the configuration ([A-Za-z0-9_.-], no leading dot): the file
  // stays inside the directory.
  fs::path path = options_.dir / (id + "-" + stamp + ".csv");
  for (int i = 2; fs::exists(path, ec); ++i)
    path = options_.dir / (id + "-" + stamp + "-" + std::to_string(i) + ".csv");
  std::lock_guard lock(a->mutex);
  if (a->recorder) return a->recorder->path().string();  // started meanwhile
  dataset::RecordingWriter::Options wo;
  wo.flush_every_frames = options_.flush_frames;
  auto w = dataset::RecordingWriter::Open(path, wo);
  if (!w) return Unexpected(w.error());
  a->recorder.emplace(std::move(*w));
  a->last_flush_us = NowUs();
  SPLATCAST_LOG_INFO("server", "recording avatar '{}' to {}", id, path.string());
  return path.string();
}

Recordings::Stopped Recordings::StopRecording(const std::string& id) {
  Stopped out;
  Avatar* a = Find(id);
  if (!a) return out;
  std::lock_guard lock(a->mutex);
  if (!a->recorder) return out;
  out.path = a->recorder->path().string();
  out.frames = uint64_t(a->recorder->frames_written());
  (void)a->recorder->Close();
  a->recorder.reset();
  return out;
}

bool Recordings::IsRecording(const std::string& id) {
  Avatar* a = Find(id);
  if (!a) return false;
  std::lock_guard lock(a->mutex);
  return a->recorder.has_value();
}

uint64_t Recordings::FramesWritten(const std::string& id) {
  Avatar* a = Find(id);
  if (!a) return 0;
  std::lock_guard lock(a->mutex);
  return a->recorder ? uint64_t(a->recorder->frames_written()) : 0;
}

void Recordings::FinishAll() {
  for (auto& [id, a] : avatars_) {
    std::lock_guard lock(a->mutex);
    if (!a->recorder) continue;
    std::string path = a->recorder->path().string();
    int64_t frames = int64_t(a->recorder->frames_written());
    Status st = a->recorder->Close();
    a->recorder.reset();
    if (st) {
      SPLATCAST_LOG_INFO("server", "recording of '{}' finished: {} frames in {}", id, frames, path);
    } else {
      SPLATCAST_LOG_ERROR("server", "recording of '{}' could not be finished: {}", id,
                          st.error().ToString());
    }
  }
}

std::vector<std::string> Recordings::Housekeeping(int64_t now_us) {
  int64_t running = 0;
  for (auto& [id, a] : avatars_) {
    std::lock_guard lock(a->mutex);
    if (a->recorder && now_us - a->last_flush_us > 500'000) {
      (void)a->recorder->Flush();
      a->last_flush_us = now_us;
    }
    if (a->recorder) running += a->recorder->bytes_written();
  }
  std::vector<std::string> stopped;
  if (other_bytes_.load() + running < options_.max_bytes) return stopped;
  for (auto& [id, a] : avatars_) {
    Stopped s = StopRecording(id);
    if (s.path.empty()) continue;
    SPLATCAST_LOG_ERROR(
        "server", "recording of '{}' stopped at recording.max_mb ({:g} MB): {} frames kept in {}",
        id, double(options_.max_bytes) / 1e6, s.frames, s.path);
    stopped.push_back(id);
  }
  return stopped;
}

// ------------------------------------------------------------------ replay

Status Recordings::StartReplay(const std::string& id, const std::string& name, bool loop,
                               std::function<void(Status)> done) {
  if (!options_.enabled)
    return Unexpected(ErrorCode::kUnavailable, "recordings are disabled (recording.enabled)");
  Avatar* a = Find(id);
  if (!a) return Unexpected(ErrorCode::kNotFound, "no avatar '" + id + "'");
  // Only plain file names inside the directory: no paths from the network.
  fs::path file = fs::path(name).filename();
  if (name.empty() || file.string() != name || name == "." || name == "..") {
    return Unexpected(ErrorCode::kInvalidArgument,
                      "recording must be a file name in the recording directory");
  }
  fs::path path = options_.dir / file;
  std::error_code ec;
  auto size = fs::file_size(path, ec);
  if (ec)
    return Unexpected(ErrorCode::kNotFound,
                      "no recording '" + core::SafeText(name, 64) + "' (" + ec.message() + ")");
  if (int64_t(size) > options_.max_replay_bytes) {
    return Unexpected(ErrorCode::kInvalidArgument,
                      fmt::format("'{}' is {:.1f} MB, more than recording.max_replay_mb ({:g} MB)",
                                  core::SafeText(name, 64), double(size) / 1e6,
                                  double(options_.max_replay_bytes) / 1e6));
  }
  {
    std::lock_guard lock(a->mutex);
    if (a->loading)
      return Unexpected(ErrorCode::kUnavailable, "a replay of '" + id + "' is still loading");
    a->loading = true;
  }
  {
    std::lock_guard lock(load_mutex_);
    load_queue_.push_back(LoadJob{id, name, path, loop, std::move(done)});
  }
  load_cv_.notify_one();
  return Ok();
}

void Recordings::StopReplay(const std::string& id) {
  Avatar* a = Find(id);
  if (!a) return;
  std::unique_ptr<Replayer> old;  // joined outside the lock
  std::lock_guard lock(a->mutex);
  old = std::move(a->replay);
}

void Recordings::LoaderLoop() {
  for (;;) {
    LoadJob job;
    {
      std::unique_lock lock(load_mutex_);
      load_cv_.wait(lock, [&] { return stop_loader_ || !load_queue_.empty(); });
      if (stop_loader_) return;
      job = std::move(load_queue_.front());
      load_queue_.pop_front();
    }
    Avatar* a = Find(job.avatar);
    auto frames = dataset::ReadSequence(job.path);
    Status outcome = Ok();
    std::unique_ptr<Replayer> old;
    {
      std::lock_guard lock(a->mutex);
      a->loading = false;
      if (frames) {
        old = std::move(a->replay);
        a->replay = std::make_unique<Replayer>(job.name, std::move(*frames), job.loop, a->mailbox,
                                               [this, a] { return PhoneLive(*a); });
        SPLATCAST_LOG_INFO("server", "replaying {} onto '{}'{}", job.name, job.avatar,
                           job.loop ? " (loop)" : "");
      } else {
        outcome = Unexpected(frames.error());
      }
    }
    old.reset();
    if (job.done) job.done(outcome);
  }
}

}  // namespace splatcast::server
