#include "metrics.h"

#include <splatcast/encode/codec.h>
#include <splatcast/osc/mocap.h>

#include <cstdio>

namespace splatcast::server {

Histogram::Histogram(std::vector<double> bounds) : bounds_(std::move(bounds)), buckets_(bounds_.size() + 1) {}

void Histogram::Observe(double seconds) {
  if (!(seconds >= 0)) seconds = 0;
  size_t i = 0;
  while (i < bounds_.size() && seconds > bounds_[i]) ++i;
  buckets_[i].fetch_add(1, std::memory_order_relaxed);
  count_.fetch_add(1, std::memory_order_relaxed);
  sum_us_.fetch_add(uint64_t(seconds * 1e6), std::memory_order_relaxed);
}

double Histogram::Quantile(double q) const {
  uint64_t n = count_.load();
  if (n == 0) return 0;
  uint64_t target = uint64_t(q * double(n)), acc = 0;
  for (size_t i = 0; i < buckets_.size(); ++i) {
    acc += buckets_[i].load();
    if (acc > target) return i < bounds_.size() ? bounds_[i] : bounds_.back();
  }
  return bounds_.back();
}

void Histogram::Write(const std::string& name, const std::string& help, const std::string& labels, std::string* out) const {
  (void)help;
  uint64_t acc = 0;
  std::string sep = labels.empty() ? "" : labels + ",";
  char buf[64];
  for (size_t i = 0; i <= bounds_.size(); ++i) {
    acc += buckets_[i].load();
    std::string le = i < bounds_.size() ? (std::snprintf(buf, sizeof(buf), "%g", bounds_[i]), std::string(buf)) : "+Inf";
    *out += name + "_bucket{" + sep + "le=\"" + le + "\"} " + std::to_string(acc) + "\n";
  }
  std::snprintf(buf, sizeof(buf), "%.6f", sum_us_.load() / 1e6);
  std::string braces = labels.empty() ? "" : "{" + labels + "}";
  *out += name + "_sum" + braces + " " + buf + "\n";
  *out += name + "_count" + braces + " " + std::to_string(count_.load()) + "\n";
}

std::vector<double> LatencyBuckets() {
  return {0.001, 0.002, 0.005, 0.010, 0.015, 0.020, 0.025, 0.030, 0.035, 0.040, 0.050, 0.060, 0.080, 0.100, 0.150, 0.250, 0.500, 1.0};
}

void WriteHeader(const std::string& name, const std::string& type, const std::string& help, std::string* out) {
  *out += "# HELP " + name + " " + help + "\n# TYPE " + name + " " + type + "\n";
}

void WriteMetric(const std::string& name, const std::string& labels, double value, std::string* out) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.17g", value);
  *out += name + (labels.empty() ? "" : "{" + labels + "}") + " " + buf + "\n";
}

std::string EscapeLabel(const std::string& value) {
  std::string out;
  for (char c : value) {
    if (c == '\\' || c == '"') out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out;
}

std::string WriteMetrics(const MetricsSnapshot& m) {
  std::string o;
  const transport::ServerCounters& tc = m.transport;
  auto one = [&](const char* name, const char* type, const char* help, double v) {
    WriteHeader(name, type, help, &o);
    WriteMetric(name, "", v, &o);
  };
  one("splatcast_up", "gauge", "1 while the server runs", m.up ? 1 : 0);
  one("splatcast_clients", "gauge", "open WebSocket connections", double(tc.sessions_open));
  one("splatcast_clients_total", "counter", "WebSocket connections accepted", double(tc.sessions_total));
  WriteHeader("splatcast_clients_rejected_total", "counter", "WebSocket connections refused, by reason", &o);
  WriteMetric("splatcast_clients_rejected_total", "reason=\"full\"", double(tc.sessions_rejected), &o);
  WriteMetric("splatcast_clients_rejected_total", "reason=\"per_ip\"", double(tc.sessions_rejected_per_ip), &o);
  WriteMetric("splatcast_clients_rejected_total", "reason=\"origin\"", double(tc.sessions_rejected_origin), &o);
  const rooms::ModelCounters& rc = m.rooms;
  WriteHeader("splatcast_clients_dropped_total", "counter", "connections dropped by the server", &o);
  WriteMetric("splatcast_clients_dropped_total", "reason=\"stalled\"", double(tc.sessions_dropped_stalled), &o);
  WriteMetric("splatcast_clients_dropped_total", "reason=\"control_overflow\"", double(tc.sessions_dropped_control_overflow), &o);
  WriteMetric("splatcast_clients_dropped_total", "reason=\"oversized_message\"", double(tc.oversized_messages), &o);
  WriteMetric("splatcast_clients_dropped_total", "reason=\"rate_limit\"", double(rc.closed_rate_limit), &o);
  WriteMetric("splatcast_clients_dropped_total", "reason=\"join_timeout\"", double(rc.closed_join_timeout), &o);
  one("splatcast_ws_messages_in_total", "counter", "client messages received", double(tc.messages_in));
  one("splatcast_ws_bytes_out_total", "counter", "bytes sent to clients", double(tc.bytes_out));
  one("splatcast_video_frames_sent_total", "counter", "video frames delivered (all clients)", double(tc.video_frames_out));
  one("splatcast_video_frames_dropped_total", "counter", "video frames skipped for lagging clients", double(tc.video_frames_dropped));
  one("splatcast_queue_bytes", "gauge", "bytes queued for all clients", double(tc.queued_bytes));
  one("splatcast_queue_bytes_max", "gauge", "the deepest client queue, bytes", double(tc.max_session_queue_bytes));
  one("splatcast_http_requests_total", "counter", "HTTP requests", double(tc.http_requests));
  one("splatcast_http_errors_total", "counter", "HTTP requests answered with a 4xx status", double(tc.http_errors));
  WriteHeader("splatcast_protocol_errors_total", "counter", "client requests refused, by reason", &o);
  for (const auto& [reason, n] : rc.refusals) WriteMetric("splatcast_protocol_errors_total", "reason=\"" + EscapeLabel(reason) + "\"", double(n), &o);
  WriteHeader("splatcast_rate_limited_messages_total", "counter", "client messages dropped by the per-session rate limits", &o);
  for (int k = 0; k < rooms::kNumMessageKinds; ++k) {
    WriteMetric("splatcast_rate_limited_messages_total", std::string("kind=\"") + rooms::ToString(rooms::MessageKind(k)) + "\"",
                double(rc.rate_limited[k]), &o);
  }
  WriteHeader("splatcast_audio_packets_total", "counter",
              "voice packets: forwarded (once per speaker packet), refused, delivered (per listener), "
              "dropped (the oldest of a listener's full audio queue)", &o);
  WriteMetric("splatcast_audio_packets_total", "result=\"forwarded\"", double(rc.audio_forwarded), &o);
  WriteMetric("splatcast_audio_packets_total", "result=\"refused\"", double(rc.audio_refused), &o);
  WriteMetric("splatcast_audio_packets_total", "result=\"delivered\"", double(tc.audio_packets_out), &o);
  WriteMetric("splatcast_audio_packets_total", "result=\"dropped\"", double(tc.audio_packets_dropped), &o);
  one("splatcast_admin_revoked_total", "counter", "sessions whose admin rights ended with a changed admin token", double(rc.admin_revoked));
  WriteHeader("splatcast_room_viewers", "gauge", "viewers per room", &o);
  for (const auto& [rid, n] : m.viewers_per_room) WriteMetric("splatcast_room_viewers", "room=\"" + EscapeLabel(rid) + "\"", double(n), &o);
  WriteHeader("splatcast_frames_rendered_total", "counter", "frames rendered per avatar", &o);
  std::string skipped, encoded, keyframes, live, latency, render, encode_h, recording;
  for (const AvatarMetrics& a : m.avatars) {
    const auto& st = a.pipeline;
    std::string l = "avatar=\"" + EscapeLabel(a.id) + "\"";
    WriteMetric("splatcast_frames_rendered_total", l, double(st.frames_rendered), &o);
    WriteMetric("splatcast_ticks_unwatched_total", l, double(st.ticks_skipped), &skipped);
    WriteMetric("splatcast_mocap_live", l, st.mocap_live ? 1 : 0, &live);
    for (const auto& s : st.streams) {
      std::string sl = l + ",stream=\"" + std::to_string(s.stream_id) + "\",codec=\"" + encode::ToString(s.codec) + "\"";
      WriteMetric("splatcast_frames_encoded_total", sl, double(s.frames_encoded), &encoded);
      WriteMetric("splatcast_keyframes_total", sl, double(s.keyframes), &keyframes);
    }
    a.latency->Write("splatcast_mocap_to_send_seconds", "", l, &latency);
    a.render->Write("splatcast_render_seconds", "", l, &render);
    a.encode->Write("splatcast_encode_seconds", "", l, &encode_h);
    WriteMetric("splatcast_recording_frames", l, double(a.recording_frames), &recording);
  }
  auto section = [&](const char* name, const char* type, const char* help, const std::string& body) {
    WriteHeader(name, type, help, &o);
    o += body;
  };
  section("splatcast_ticks_unwatched_total", "counter", "frame periods skipped because nobody watched", skipped);
  section("splatcast_mocap_live", "gauge", "1 while mocap drove the avatar within the last second", live);
  section("splatcast_frames_encoded_total", "counter", "frames encoded per stream", encoded);
  section("splatcast_keyframes_total", "counter", "IDR/JPEG keyframes per stream", keyframes);
  section("splatcast_mocap_to_send_seconds", "histogram", "mocap packet arrival to chunk handed to the transport", latency);
  section("splatcast_render_seconds", "histogram", "mapper + FLAME + binding + render time per frame", render);
  section("splatcast_encode_seconds", "histogram", "encode time per frame and stream", encode_h);
  section("splatcast_recording_frames", "gauge", "frames written to the active recording", recording);
  if (m.ingest) {
    std::string datagrams, msgs, errors, frames, drops;
    for (const auto& l : *m.ingest) {
      std::string lab = "listener=\"" + EscapeLabel(l.name) + "\",protocol=\"" + std::string(osc::ToString(l.protocol)) + "\"";
      WriteMetric("splatcast_ingest_datagrams_total", lab, double(l.datagrams), &datagrams);
      for (int k = 0; k < osc::kNumMessageKinds; ++k) {
        if (l.messages[size_t(k)] == 0) continue;
        WriteMetric("splatcast_ingest_messages_total", lab + ",kind=\"" + std::string(osc::ToString(osc::MessageKind(k))) + "\"", double(l.messages[size_t(k)]), &msgs);
      }
      WriteMetric("splatcast_ingest_errors_total", lab + ",reason=\"parse\"", double(l.parse_errors), &errors);
      WriteMetric("splatcast_ingest_errors_total", lab + ",reason=\"unknown_sender\"", double(l.unknown_senders), &errors);
      WriteMetric("splatcast_ingest_errors_total", lab + ",reason=\"rate_limited\"", double(l.rate_limited), &errors);
      WriteMetric("splatcast_ingest_frames_total", lab, double(l.frames_committed), &frames);
      WriteMetric("splatcast_ingest_kernel_drops_total", lab, double(l.kernel_drops), &drops);
    }
    section("splatcast_ingest_datagrams_total", "counter", "UDP datagrams received", datagrams);
    section("splatcast_ingest_messages_total", "counter", "mocap messages decoded, by kind", msgs);
    section("splatcast_ingest_errors_total", "counter", "datagrams rejected, by reason", errors);
    section("splatcast_ingest_frames_total", "counter", "mocap frames committed", frames);
    section("splatcast_ingest_kernel_drops_total", "counter", "datagrams the kernel dropped: the socket's receive buffer was full (SO_RXQ_OVFL)", drops);
  }
  return o;
}

}  // namespace splatcast::server
