// Recording and replay of mocap, per avatar: CSV recordings within a directory quota, replays of
// them (and the idle animation) into the avatar's mailbox. Replay files are read on a loader
// thread, never on the caller's (the WebSocket service thread), and only up to a size limit.
#pragma once

#include <splatcast/arkit/blendshapes.h>
#include <splatcast/core/latest_value.h>
#include <splatcast/core/result.h>
#include <splatcast/dataset/sequence.h>

#include <condition_variable>
#include <deque>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "replayer.h"

namespace splatcast::server {

struct RecordingOptions {
  bool enabled = true;
  std::filesystem::path dir = "recordings";
  int flush_frames = 30;
  int64_t max_bytes = 1024'000'000;  // recording.max_mb
  int max_files = 1000;
  int64_t max_replay_bytes = 256'000'000;  // recording.max_replay_mb
};

class Recordings {
 public:
  using Mailbox = Replayer::Mailbox;
  explicit Recordings(RecordingOptions options);
  ~Recordings();  // Shutdown(), then closes recordings
  // Stops the loader and every replay (before the transport goes: loader callbacks send).
  void Shutdown();

  // Setup, before any other call.
  void AddAvatar(const std::string& id, std::shared_ptr<Mailbox> mailbox);
  // The idle animation: "builtin" or a recording file, looped while no phone or replay drives it.
  Status StartIdle(const std::string& id, const std::string& spec);

  // A phone frame reached the avatar (ingest thread): liveness, and a row when recording.
  void OnPhoneFrame(const std::string& id, const arkit::BlendshapeFrame& frame, int64_t now_us);

  // Starts recording (or returns the running one's path); errors name the quota or the I/O problem.
  Result<std::string> StartRecording(const std::string& id);
  struct Stopped {
    std::string path;  // "" = nothing was recording
    uint64_t frames = 0;
  };
  Stopped StopRecording(const std::string& id);
  bool IsRecording(const std::string& id);
  uint64_t FramesWritten(const std::string& id);
  void RefuseNewRecordings() { refuse_new_.store(true); }  // draining
  // Closes every recording, logging each (drain and shutdown).
  void FinishAll();

  // Checks `name` (a file in the directory, within the size limit) and queues it for the loader;
  // `done` runs on the loader thread with the outcome. An error here means nothing was queued.
  Status StartReplay(const std::string& id, const std::string& name, bool loop,
                     std::function<void(Status)> done);
  void StopReplay(const std::string& id);

  // What feeds the avatar's mailbox now, as the room's mocap status shows it: a phone (a frame
  // within `phone_window_us`), a replay, the idle animation, or nothing.
  enum class Driver { kNone, kPhone, kReplay, kIdle };
  Driver DriverOf(const std::string& id, int64_t now_us, int64_t phone_window_us = 2'000'000);
  // When the latest phone frame reached the avatar (steady clock; 0 = never).
  int64_t LastPhoneFrameUs(const std::string& id);

  // Every ~100 ms: flushes running recordings (at most 0.5 s lost on a crash) and stops them all
  // once the directory passes its size quota. Returns the avatars whose recording stopped.
  std::vector<std::string> Housekeeping(int64_t now_us);

 private:
  struct Avatar;
  struct LoadJob {
    std::string avatar;
    std::string name;
    std::filesystem::path path;
    bool loop = false;
    std::function<void(Status)> done;
  };
  Avatar* Find(const std::string& id);
  bool PhoneLive(const Avatar& a) const;
  std::string QuotaRefusal();  // why no recording may start now, or ""
  void LoaderLoop();

  const RecordingOptions options_;
  std::map<std::string, std::unique_ptr<Avatar>> avatars_;  // keys fixed after setup
  std::atomic<int64_t> other_bytes_{0};  // the directory minus the running recordings
  std::atomic<bool> refuse_new_{false};

  std::mutex load_mutex_;
  std::condition_variable load_cv_;
  std::deque<LoadJob> load_queue_;
  bool stop_loader_ = false;
  std::thread loader_;
};

}  // namespace splatcast::server
