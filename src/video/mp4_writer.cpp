#include <splatcast/video/mp4_writer.h>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/imgutils.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
}

#include <string>

#include "av_error.h"

namespace splatcast::video {

// Teardown order: encoder context, frames, packet, scaler, then the muxer (after its trailer).
struct VideoWriter::State {
  std::string path;
  int width = 0, height = 0;
  AVFormatContext* format = nullptr;
  AVCodecContext* codec = nullptr;
  AVStream* stream = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* packet = nullptr;
  SwsContext* sws = nullptr;
  int64_t frames = 0;
  bool open = false;      // header written, trailer pending
  bool io_open = false;

  ~State() {
    avcodec_free_context(&codec);
    av_frame_free(&frame);
    av_packet_free(&packet);
    sws_freeContext(sws);
    if (format) {
      if (io_open) avio_closep(&format->pb);
      avformat_free_context(format);
    }
  }

  Unexpected Fail(const std::string& what, int code) const {
    return Unexpected(ErrorCode::kIo, "video: " + path + ": " + what + ": " + AvError(code));
  }

  // Sends one frame (or nullptr to flush) and writes every packet that comes out.
  Status Encode(AVFrame* f) {
    int rc = avcodec_send_frame(codec, f);
    if (rc < 0) return Fail("encoding", rc);
    for (;;) {
      rc = avcodec_receive_packet(codec, packet);
      if (rc == AVERROR(EAGAIN) || rc == AVERROR_EOF) return Ok();
      if (rc < 0) return Fail("encoding", rc);
      // Without a duration the mp4 muxer's edit list drops the last frame.
      if (packet->duration == 0) packet->duration = 1;
      av_packet_rescale_ts(packet, codec->time_base, stream->time_base);
      packet->stream_index = stream->index;
      rc = av_interleaved_write_frame(format, packet);
      av_packet_unref(packet);
      if (rc < 0) return Fail("writing", rc);
    }
  }
};

VideoWriter::VideoWriter(std::unique_ptr<State> state) : state_(std::move(state)) {}
VideoWriter::~VideoWriter() { (void)Close(); }
int64_t VideoWriter::frames_written() const { return state_->frames; }

Result<std::unique_ptr<VideoWriter>> VideoWriter::Open(const std::string& path, int width,
                                                       int height,
                                                       const VideoWriterOptions& options) {
  if (width <= 0 || height <= 0 || width % 2 || height % 2)
    return Unexpected(ErrorCode::kInvalidArgument,
                      "video: " + path + ": H.264 (yuv420p) needs an even, positive size, got " +
                          std::to_string(width) + "x" + std::to_string(height));
  if (options.fps <= 0 || options.fps > 1000)
    return Unexpected(ErrorCode::kInvalidArgument,
                      "video: fps must be in 1..1000, got " + std::to_string(options.fps));
  auto st = std::make_unique<State>();
  st->path = path;
  st->width = width;
  st->height = height;
  int rc = avformat_alloc_output_context2(&st->format, nullptr, nullptr, path.c_str());
  if (rc < 0 || !st->format)
    return Unexpected(ErrorCode::kInvalidArgument,
                      "video: " + path + ": no container for this file extension (" + AvError(rc) + ")");
  const AVCodec* enc = avcodec_find_encoder_by_name("libx264");
  if (!enc) enc = avcodec_find_encoder(AV_CODEC_ID_H264);
  if (!enc) return Unexpected(ErrorCode::kUnavailable, "video: no H.264 encoder in this FFmpeg");
  st->stream = avformat_new_stream(st->format, nullptr);
  st->codec = avcodec_alloc_context3(enc);
  st->frame = av_frame_alloc();
  st->packet = av_packet_alloc();
  if (!st->stream || !st->codec || !st->frame || !st->packet)
    return Unexpected(ErrorCode::kInternal, "video: out of memory");
  st->codec->width = width;
  st->codec->height = height;
  st->codec->pix_fmt = AV_PIX_FMT_YUV420P;
  st->codec->time_base = AVRational{1, options.fps};
  st->codec->framerate = AVRational{options.fps, 1};
  st->codec->gop_size = options.fps * 2;
  if (st->format->oformat->flags & AVFMT_GLOBALHEADER)
    st->codec->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  AVDictionary* opts = nullptr;
  if (std::string(enc->name) == "libx264") {
    av_dict_set(&opts, "preset", options.preset.c_str(), 0);
    av_dict_set(&opts, "crf", std::to_string(options.crf).c_str(), 0);
  }
  rc = avcodec_open2(st->codec, enc, &opts);
  av_dict_free(&opts);
  if (rc < 0) return st->Fail("opening the encoder", rc);
  rc = avcodec_parameters_from_context(st->stream->codecpar, st->codec);
  if (rc < 0) return st->Fail("stream parameters", rc);
  st->stream->time_base = st->codec->time_base;
  st->frame->format = AV_PIX_FMT_YUV420P;
  st->frame->width = width;
  st->frame->height = height;
  rc = av_frame_get_buffer(st->frame, 0);
  if (rc < 0) return st->Fail("frame buffer", rc);
  if (!(st->format->oformat->flags & AVFMT_NOFILE)) {
    rc = avio_open(&st->format->pb, path.c_str(), AVIO_FLAG_WRITE);
    if (rc < 0) return st->Fail("creating the file", rc);
    st->io_open = true;
  }
  rc = avformat_write_header(st->format, nullptr);
  if (rc < 0) return st->Fail("writing the header", rc);
  st->open = true;
  return std::unique_ptr<VideoWriter>(new VideoWriter(std::move(st)));
}

Status VideoWriter::Write(const core::Image& img) {
  State& s = *state_;
  if (!s.open) return Unexpected(ErrorCode::kInvalidArgument, "video: " + s.path + ": writer is closed");
  if (img.width != s.width || img.height != s.height || (img.channels != 3 && img.channels != 4) ||
      img.pixels.size() != size_t(img.width) * img.height * img.channels)
    return Unexpected(ErrorCode::kInvalidArgument,
                      "video: " + s.path + ": frame is " + std::to_string(img.width) + "x" +
                          std::to_string(img.height) + "x" + std::to_string(img.channels) +
                          ", expected " + std::to_string(s.width) + "x" + std::to_string(s.height) +
                          " RGB or RGBA");
  const AVPixelFormat src = img.channels == 4 ? AV_PIX_FMT_RGBA : AV_PIX_FMT_RGB24;
  s.sws = sws_getCachedContext(s.sws, s.width, s.height, src, s.width, s.height,
                               AV_PIX_FMT_YUV420P, SWS_BILINEAR, nullptr, nullptr, nullptr);
  if (!s.sws) return Unexpected(ErrorCode::kInternal, "video: no colour converter");
  int rc = av_frame_make_writable(s.frame);
  if (rc < 0) return s.Fail("frame buffer", rc);
  const uint8_t* planes[1] = {img.pixels.data()};
  const int strides[1] = {img.width * img.channels};
  sws_scale(s.sws, planes, strides, 0, s.height, s.frame->data, s.frame->linesize);
  s.frame->pts = s.frames;
  SPLATCAST_RETURN_IF_ERROR(s.Encode(s.frame));
  ++s.frames;
  return Ok();
}

Status VideoWriter::Close() {
  State& s = *state_;
  if (!s.open) return Ok();
  s.open = false;
  SPLATCAST_RETURN_IF_ERROR(s.Encode(nullptr));
  const int rc = av_write_trailer(s.format);
  if (rc < 0) return s.Fail("writing the trailer", rc);
  return Ok();
}

}  // namespace splatcast::video
