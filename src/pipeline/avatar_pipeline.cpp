#include <splatcast/pipeline/avatar_pipeline.h>

#include <algorithm>
#include <chrono>

#include <splatcast/core/log.h>

namespace splatcast::pipeline {
namespace {

using Clock = std::chrono::steady_clock;

int64_t NowUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(Clock::now().time_since_epoch()).count();
}

}  // namespace

struct AvatarPipeline::Stream {
  uint32_t id = 0;
  std::unique_ptr<encode::VideoEncoder> encoder;
  std::atomic<int> viewers{0};
  std::atomic<bool> keyframe_wanted{true};
  int64_t last_keyframe_us = 0;  // pipeline thread only
  uint32_t next_frame_id = 1;    // pipeline thread only
  encode::EncodedFrame out;      // reused buffer
  StreamStatsSnapshot stats;     // under mutex_
};

AvatarPipeline::AvatarPipeline(const PipelineOptions& options, std::unique_ptr<FrameSource> source,
                               std::shared_ptr<Mailbox> mailbox, ChunkSink* sink)
    : options_(options), source_(std::move(source)), mailbox_(std::move(mailbox)), sink_(sink),
      filter_(options.one_euro) {}

Result<std::unique_ptr<AvatarPipeline>> AvatarPipeline::Start(const PipelineOptions& options,
                                                              std::unique_ptr<FrameSource> source,
                                                              std::vector<StreamSpec> streams,
                                                              std::shared_ptr<Mailbox> mailbox, ChunkSink* sink) {
  if (options.fps < 1 || options.fps > 240) {
    return Unexpected(ErrorCode::kInvalidArgument, "pipeline '" + options.avatar_id + "': fps outside 1..240");
  }
  if (!source || !mailbox || !sink) {
    return Unexpected(ErrorCode::kInvalidArgument, "pipeline '" + options.avatar_id + "': missing source, mailbox or sink");
  }
  std::unique_ptr<AvatarPipeline> p(new AvatarPipeline(options, std::move(source), std::move(mailbox), sink));
  for (auto& spec : streams) {
    spec.encoder.width = options.width;
    spec.encoder.height = options.height;
    spec.encoder.fps = options.fps;
    auto enc = encode::CreateVideoEncoder(spec.encoder);
    if (!enc) {
      return Unexpected(enc.error().WithContext("avatar '" + options.avatar_id + "' stream " +
                                                std::to_string(spec.stream_id)));
    }
    auto s = std::make_unique<Stream>();
    s->id = spec.stream_id;
    s->stats.stream_id = spec.stream_id;
    s->stats.codec = spec.encoder.codec;
    s->stats.codec_string = (*enc)->CodecString();
    s->encoder = std::move(*enc);
    p->streams_.push_back(std::move(s));
  }
  p->thread_ = std::thread([raw = p.get()] { raw->Run(); });
  return p;
}

AvatarPipeline::~AvatarPipeline() { Stop(); }

void AvatarPipeline::Stop() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
}

void AvatarPipeline::SetViewers(uint32_t stream_id, int viewers) {
  for (auto& s : streams_) {
    if (s->id != stream_id) continue;
    int before = s->viewers.exchange(viewers);
    if (before == 0 && viewers > 0) s->keyframe_wanted.store(true);
  }
}

void AvatarPipeline::RequestKeyframe(uint32_t stream_id) {
  for (auto& s : streams_) {
    if (s->id == stream_id) s->keyframe_wanted.store(true);
  }
}

void AvatarPipeline::SetView(const ViewParams& view) {
  std::lock_guard lock(mutex_);
  view_ = view;
}

ViewParams AvatarPipeline::View() const {
  std::lock_guard lock(mutex_);
  return view_;
}

void AvatarPipeline::SetOverride(std::optional<arkit::BlendshapeFrame> frame) {
  std::lock_guard lock(mutex_);
  override_ = std::move(frame);
}

bool AvatarPipeline::HasOverride() const {
  std::lock_guard lock(mutex_);
  return override_.has_value();
}

void AvatarPipeline::ReplaceSource(std::unique_ptr<FrameSource> source) {
  if (!source) return;
  std::unique_ptr<FrameSource> unused;
  std::lock_guard lock(mutex_);
  unused = std::move(next_source_);  // a reload not yet picked up is superseded
  next_source_ = std::move(source);
}

std::string AvatarPipeline::CodecString(uint32_t stream_id) const {
  for (const auto& s : streams_) {
    if (s->id == stream_id) return s->encoder->CodecString();
  }
  return "";
}

encode::Codec AvatarPipeline::StreamCodec(uint32_t stream_id) const {
  for (const auto& s : streams_) {
    if (s->id == stream_id) return s->encoder->options().codec;
  }
  return encode::Codec::kH264;
}

std::vector<uint32_t> AvatarPipeline::StreamIds() const {
  std::vector<uint32_t> ids;
  for (const auto& s : streams_) ids.push_back(s->id);
  return ids;
}

bool AvatarPipeline::MocapLive() const {
  int64_t last = last_mocap_us_.load();
  return last > 0 && NowUs() - last < int64_t(options_.live_timeout_ms) * 1000;
}

PipelineStatsSnapshot AvatarPipeline::Stats() const {
  std::lock_guard lock(mutex_);
  PipelineStatsSnapshot st = stats_;
  st.mocap_live = MocapLive();
  st.streams.clear();
  for (const auto& s : streams_) {
    StreamStatsSnapshot ss = s->stats;
    ss.viewers = s->viewers.load();
    st.streams.push_back(ss);
  }
  return st;
}

void AvatarPipeline::Run() {
  const auto period = std::chrono::microseconds(1'000'000 / options_.fps);
  uint64_t seen = 0;
  arkit::BlendshapeFrame current;
  Clock::time_point last_render = Clock::now() - period;
  while (!stop_.load()) {
    bool watched = std::any_of(streams_.begin(), streams_.end(), [](const auto& s) { return s->viewers.load() > 0; });
    if (!watched) {
      // Nobody watches: keep the newest frame at hand, render nothing.
      if (auto f = mailbox_->WaitNewer(seen, std::chrono::milliseconds(100))) {
        current = f->value;
        seen = f->version;
        last_mocap_us_.store(current.receive_time_us > 0 ? current.receive_time_us : NowUs());
      } else if (mailbox_->Version() <= seen) {
        std::this_thread::sleep_for(std::chrono::milliseconds(5));  // closed mailbox: no busy loop
      }
      std::lock_guard lock(mutex_);
      ++stats_.ticks_skipped;
      continue;
    }
    auto earliest = last_render + period * 9 / 10;
    auto latest = last_render + (MocapLive() ? period * 3 / 2 : period);
    std::this_thread::sleep_until(earliest);
    bool fresh = false;
    auto now = Clock::now();
    auto wait = latest > now ? latest - now : Clock::duration::zero();
    if (auto f = mailbox_->WaitNewer(seen, wait)) {
      current = f->value;
      seen = f->version;
      fresh = true;
      last_mocap_us_.store(current.receive_time_us > 0 ? current.receive_time_us : NowUs());
    } else if (Clock::now() < latest) {
      std::this_thread::sleep_until(latest);  // a closed mailbox returns at once
    }
    if (stop_.load()) break;
    last_render = Clock::now();
    RenderAndEncode(current, fresh);
  }
}

void AvatarPipeline::RenderAndEncode(const arkit::BlendshapeFrame& mocap, bool fresh_mocap) {
  int64_t start = NowUs();
  arkit::BlendshapeFrame frame = mocap;
  ViewParams view;
  std::unique_ptr<FrameSource> retired;  // destroyed after the lock, on this thread
  {
    std::lock_guard lock(mutex_);
    if (next_source_) {
      retired = std::move(source_);
      source_ = std::move(next_source_);
    }
    view = view_;
    if (override_) {
      frame = *override_;
      frame.receive_time_us = 0;  // not mocap: no latency to report
      frame.timestamp_s = 0;
      fresh_mocap = false;
    }
  }
  if (options_.smoothing) {
    filter_.Apply(frame, last_smooth_us_ ? (start - last_smooth_us_) / 1e6 : 0.0);
    last_smooth_us_ = start;
  }
  Status st = source_->Render(frame, view, options_.width, options_.height, &image_);
  int64_t rendered = NowUs();
  if (!st) {
    std::lock_guard lock(mutex_);
    if (stats_.render_errors++ == 0) {
      SPLATCAST_LOG_ERROR("pipeline", "avatar '{}': render failed: {}", options_.avatar_id, st.error().ToString());
    }
    return;
  }
  {
    std::lock_guard lock(mutex_);
    ++stats_.frames_rendered;
    double ms = (rendered - start) / 1000.0;
    stats_.render_ms_total += ms;
    stats_.render_ms_max = std::max(stats_.render_ms_max, ms);
  }
  for (auto& s : streams_) {
    if (s->viewers.load() <= 0) continue;
    int64_t enc_start = NowUs();
    bool force = false;
    if (s->keyframe_wanted.load() &&
        (s->last_keyframe_us == 0 || enc_start - s->last_keyframe_us >= int64_t(options_.min_idr_interval_ms) * 1000)) {
      force = true;
      s->keyframe_wanted.store(false);
    }
    Status es = s->encoder->Encode(image_, force, &s->out);
    int64_t enc_end = NowUs();
    if (!es) {
      std::lock_guard lock(mutex_);
      if (stats_.render_errors++ == 0) {
        SPLATCAST_LOG_ERROR("pipeline", "avatar '{}': encode failed: {}", options_.avatar_id, es.error().ToString());
      }
      continue;
    }
    if (s->out.keyframe) s->last_keyframe_us = enc_end;
    EncodedChunk chunk;
    chunk.stream_id = s->id;
    chunk.frame_id = s->next_frame_id++;
    chunk.keyframe = s->out.keyframe;
    chunk.data = &s->out.data;
    chunk.mocap_capture_time_s = fresh_mocap ? frame.timestamp_s : 0;
    chunk.mocap_receive_time_us = fresh_mocap ? frame.receive_time_us : 0;
    chunk.mocap_sequence = frame.sequence;
    chunk.render_start_us = start;
    chunk.render_us = uint32_t(rendered - start);
    chunk.encode_us = uint32_t(enc_end - enc_start);
    {
      std::lock_guard lock(mutex_);
      ++s->stats.frames_encoded;
      s->stats.keyframes += s->out.keyframe ? 1 : 0;
      s->stats.bytes += s->out.data.size();
      double ms = (enc_end - enc_start) / 1000.0;
      s->stats.encode_ms_total += ms;
      s->stats.encode_ms_max = std::max(s->stats.encode_ms_max, ms);
    }
    sink_->OnChunk(chunk);
  }
}

}  // namespace splatcast::pipeline
