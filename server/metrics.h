// Prometheus text-format building blocks: fixed-bucket histograms with atomic counters.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <splatcast/ingest/ingest.h>
#include <splatcast/pipeline/avatar_pipeline.h>
#include <splatcast/rooms/room_model.h>
#include <splatcast/transport/websocket_server.h>

namespace splatcast::server {

class Histogram {
 public:
  // Upper bounds in seconds, ascending.
  explicit Histogram(std::vector<double> bounds);
  void Observe(double seconds);
  // Appends "# TYPE", the _bucket lines, _sum and _count. `labels` like `avatar="a"` or "".
  void Write(const std::string& name, const std::string& help, const std::string& labels, std::string* out) const;
  uint64_t Count() const { return count_.load(); }
  // Approximate quantile from the buckets (upper bound of the bucket holding it).
  double Quantile(double q) const;

 private:
  std::vector<double> bounds_;
  std::vector<std::atomic<uint64_t>> buckets_;  // per bound, plus +Inf
  std::atomic<uint64_t> count_{0};
  std::atomic<uint64_t> sum_us_{0};
};

// Latency buckets from 1 ms to 1 s.
std::vector<double> LatencyBuckets();

// "name{labels} value\n" with # HELP / # TYPE lines emitted once per name by the caller.
void WriteMetric(const std::string& name, const std::string& labels, double value, std::string* out);
void WriteHeader(const std::string& name, const std::string& type, const std::string& help, std::string* out);
std::string EscapeLabel(const std::string& value);

// Everything /metrics reports, read from the modules at one moment.
struct AvatarMetrics {
  std::string id;
  pipeline::PipelineStatsSnapshot pipeline;
  const Histogram* latency = nullptr;  // mocap receive -> handed to the transport
  const Histogram* render = nullptr;
  const Histogram* encode = nullptr;
  uint64_t recording_frames = 0;
};

struct MetricsSnapshot {
  bool up = true;
  transport::ServerCounters transport;
  rooms::ModelCounters rooms;
  std::map<std::string, size_t> viewers_per_room;
  std::vector<AvatarMetrics> avatars;
  std::optional<std::vector<ingest::ListenerStats>> ingest;  // nullopt: no listeners
};

// The Prometheus text of the daemon's own metrics (lifecycle adds the capacity ones).
std::string WriteMetrics(const MetricsSnapshot& m);

}  // namespace splatcast::server
