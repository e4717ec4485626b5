// One avatar's live stage: the newest mocap frame -> (One-Euro) -> FrameSource (mapper, FLAME,
// binding, render) -> one encode per stream -> ChunkSink, on its own thread.
//
// Scheduling: a frame is rendered as soon as new mocap arrives, but never sooner than 0.9 of the
// frame period after the previous one, and at least once per period (1.5 periods while mocap
// is live, so a phone at the output rate is never raced by the clock). That keeps mocap-to-
// render wait near zero instead of half a period. Streams without viewers are not encoded; an
// avatar with no watched stream is not rendered at all.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <splatcast/arkit/blendshapes.h>
#include <splatcast/core/latest_value.h>
#include <splatcast/core/result.h>
#include <splatcast/encode/encoder.h>
#include <splatcast/pipeline/frame_source.h>
#include <splatcast/pipeline/one_euro.h>

namespace splatcast::pipeline {

using Mailbox = core::LatestValue<arkit::BlendshapeFrame>;

struct EncodedChunk {
  uint32_t stream_id = 0;
  uint32_t frame_id = 0;
  bool keyframe = false;
  const std::vector<uint8_t>* data = nullptr;  // valid during OnChunk only
  double mocap_capture_time_s = 0;
  int64_t mocap_receive_time_us = 0;
  uint64_t mocap_sequence = 0;
  int64_t render_start_us = 0;
  uint32_t render_us = 0;
  uint32_t encode_us = 0;
};

class ChunkSink {
 public:
  virtual ~ChunkSink() = default;
  // Called on the pipeline thread for every encoded frame; must not block for long.
  virtual void OnChunk(const EncodedChunk& chunk) = 0;
};

struct StreamSpec {
  uint32_t stream_id = 0;
  encode::EncoderOptions encoder;  // width/height/fps are taken from PipelineOptions
};

struct PipelineOptions {
  std::string avatar_id;
  int fps = 30;
  int width = 512;
  int height = 512;
  bool smoothing = false;
  OneEuroOptions one_euro;
  int min_idr_interval_ms = 250;   // keyframe requests closer than this are deferred
  int live_timeout_ms = 1000;      // mocap older than this is "not live"
};

struct StreamStatsSnapshot {
  uint32_t stream_id = 0;
  std::string codec_string;
  encode::Codec codec = encode::Codec::kH264;
  int viewers = 0;
  uint64_t frames_encoded = 0;
  uint64_t keyframes = 0;
  uint64_t bytes = 0;
  double encode_ms_total = 0;
  double encode_ms_max = 0;
};

struct PipelineStatsSnapshot {
  uint64_t frames_rendered = 0;
  uint64_t ticks_skipped = 0;       // periods with nobody watching
  uint64_t render_errors = 0;
  double render_ms_total = 0;
  double render_ms_max = 0;
  bool mocap_live = false;
  std::vector<StreamStatsSnapshot> streams;
};

class AvatarPipeline {
 public:
  // Opens every stream's encoder and starts the thread. `mailbox` and `sink` must outlive it.
  static Result<std::unique_ptr<AvatarPipeline>> Start(const PipelineOptions& options,
                                                       std::unique_ptr<FrameSource> source,
                                                       std::vector<StreamSpec> streams,
                                                       std::shared_ptr<Mailbox> mailbox, ChunkSink* sink);
  ~AvatarPipeline();  // stops and joins
  // Stops and joins the thread: no OnChunk after it returns. The controls still work (and do
  // nothing), so the sink's other threads may keep using the object until it is destroyed.
  void Stop();

  // Thread-safe controls.
  void SetViewers(uint32_t stream_id, int viewers);
  void RequestKeyframe(uint32_t stream_id);
  void SetView(const ViewParams& view);
  ViewParams View() const;
  // Manual blendshapes replace mocap while set; nullopt hands control back to mocap.
  void SetOverride(std::optional<arkit::BlendshapeFrame> frame);
  bool HasOverride() const;
  // Hot reload (SIGHUP): the pipeline thread switches to `source` before its next frame and
  // destroys the old one there; viewers, encoders and frame ids carry on.
  void ReplaceSource(std::unique_ptr<FrameSource> source);

  const PipelineOptions& options() const { return options_; }
  // The WebCodecs codec string of a stream ("" if unknown).
  std::string CodecString(uint32_t stream_id) const;
  encode::Codec StreamCodec(uint32_t stream_id) const;
  std::vector<uint32_t> StreamIds() const;
  PipelineStatsSnapshot Stats() const;
  bool MocapLive() const;

 private:
  struct Stream;
  AvatarPipeline(const PipelineOptions& options, std::unique_ptr<FrameSource> source,
                 std::shared_ptr<Mailbox> mailbox, ChunkSink* sink);
  void Run();
  void RenderAndEncode(const arkit::BlendshapeFrame& frame, bool fresh_mocap);

  PipelineOptions options_;
  std::unique_ptr<FrameSource> source_;
  std::shared_ptr<Mailbox> mailbox_;
  ChunkSink* sink_;
  std::vector<std::unique_ptr<Stream>> streams_;
  OneEuroFilter filter_;
  int64_t last_smooth_us_ = 0;  // pipeline thread only

  mutable std::mutex mutex_;  // guards view_, override_, next_source_, stats_, stream counters
  ViewParams view_;
  std::optional<arkit::BlendshapeFrame> override_;
  std::unique_ptr<FrameSource> next_source_;  // set by ReplaceSource, taken by the pipeline thread
  PipelineStatsSnapshot stats_;
  std::atomic<bool> stop_{false};
  std::atomic<int64_t> last_mocap_us_{0};
  core::Image image_;
  std::thread thread_;
};

}  // namespace splatcast::pipeline
