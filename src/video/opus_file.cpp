#include <splatcast/video/opus_file.h>

extern "C" {
#include <libavformat/avformat.h>
#include <libavutil/channel_layout.h>
#include <libavutil/mem.h>
}

#include <algorithm>
#include <cstring>
#include <limits>
#include <memory>

#include "av_error.h"

namespace splatcast::video {
namespace {

struct FormatDeleter {
  void operator()(AVFormatContext* f) const {
    if (!f) return;
    if (f->pb) avio_closep(&f->pb);
    avformat_free_context(f);
  }
};

// The Opus identification header (RFC 7845 §5.1) libavformat's Ogg muxer takes as extradata.
std::vector<uint8_t> OpusHead() {
  std::vector<uint8_t> h = {'O', 'p', 'u', 's', 'H', 'e', 'a', 'd', 1, 1};
  const uint16_t pre_skip = 312;  // libopus' usual encoder delay at 48 kHz
  const uint32_t rate = 48000;
  h.push_back(uint8_t(pre_skip & 0xff));
  h.push_back(uint8_t(pre_skip >> 8));
  for (int i = 0; i < 4; ++i) h.push_back(uint8_t(rate >> (8 * i)));
  h.insert(h.end(), {0, 0, 0});  // output gain 0, mapping family 0
  return h;
}

}  // namespace

Status WriteOggOpus(const std::string& path, const std::vector<OpusTrack>& tracks) {
  int64_t t0 = std::numeric_limits<int64_t>::max();
  for (const auto& t : tracks) {
    for (const auto& p : t.packets) t0 = std::min(t0, p.capture_us);
  }
  if (t0 == std::numeric_limits<int64_t>::max()) {
    return Unexpected(ErrorCode::kInvalidArgument, "ogg: " + path + ": no audio packets to write");
  }
  auto fail = [&](const std::string& what, int code) {
    return Unexpected(ErrorCode::kIo, "ogg: " + path + ": " + what + ": " + AvError(code));
  };
  AVFormatContext* raw = nullptr;
  int rc = avformat_alloc_output_context2(&raw, nullptr, "ogg", path.c_str());
  std::unique_ptr<AVFormatContext, FormatDeleter> format(raw);
  if (rc < 0) return fail("no Ogg muxer", rc);
  const std::vector<uint8_t> head = OpusHead();
  for (const auto& t : tracks) {
    AVStream* s = avformat_new_stream(format.get(), nullptr);
    if (!s) return fail("new stream", AVERROR(ENOMEM));
    s->codecpar->codec_type = AVMEDIA_TYPE_AUDIO;
    s->codecpar->codec_id = AV_CODEC_ID_OPUS;
    s->codecpar->sample_rate = 48000;
    av_channel_layout_default(&s->codecpar->ch_layout, 1);
    s->codecpar->extradata = static_cast<uint8_t*>(av_mallocz(head.size() + AV_INPUT_BUFFER_PADDING_SIZE));
    if (!s->codecpar->extradata) return fail("extradata", AVERROR(ENOMEM));
    std::memcpy(s->codecpar->extradata, head.data(), head.size());
    s->codecpar->extradata_size = int(head.size());
    s->time_base = {1, 48000};
    av_dict_set(&s->metadata, "title", t.name.c_str(), 0);
  }
  if ((rc = avio_open(&format->pb, path.c_str(), AVIO_FLAG_WRITE)) < 0) return fail("open", rc);
  if ((rc = avformat_write_header(format.get(), nullptr)) < 0) return fail("header", rc);
  // Interleave by capture time, as the muxer wants.
  struct Item {
    int64_t pts;
    int stream;
    const std::vector<uint8_t>* data;
  };
  std::vector<Item> items;
  for (size_t i = 0; i < tracks.size(); ++i) {
    int64_t last = -1;
    for (const auto& p : tracks[i].packets) {
      int64_t pts = (p.capture_us - t0) * 48 / 1000;  // 48 kHz samples
      pts = std::max(pts, last + 960);                // one 20 ms frame at least after the last
      last = pts;
      items.push_back({pts, int(i), &p.data});
    }
  }
  std::stable_sort(items.begin(), items.end(), [](const Item& a, const Item& b) { return a.pts < b.pts; });
  AVPacket* packet = av_packet_alloc();
  if (!packet) return fail("packet", AVERROR(ENOMEM));
  for (const Item& it : items) {
    if ((rc = av_new_packet(packet, int(it.data->size()))) < 0) break;
    std::memcpy(packet->data, it.data->data(), it.data->size());
    packet->stream_index = it.stream;
    packet->pts = packet->dts = av_rescale_q(it.pts, {1, 48000}, format->streams[it.stream]->time_base);
    packet->duration = av_rescale_q(960, {1, 48000}, format->streams[it.stream]->time_base);
    rc = av_interleaved_write_frame(format.get(), packet);
    av_packet_unref(packet);
    if (rc < 0) break;
  }
  av_packet_free(&packet);
  if (rc < 0) return fail("write", rc);
  if ((rc = av_write_trailer(format.get())) < 0) return fail("trailer", rc);
  return Ok();
}

}  // namespace splatcast::video
