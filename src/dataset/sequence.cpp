#include <splatcast/dataset/sequence.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <numbers>

#include <fmt/format.h>

#include <splatcast/arkit/orders.h>
#include <splatcast/core/file.h>

namespace splatcast::dataset {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

// Splits text into lines (LF or CRLF), skipping a UTF-8 BOM; keeps 1-based line numbers.
struct Line {
  std::string_view text;
  int number;
};

std::vector<Line> SplitLines(std::string_view text) {
  if (text.starts_with("\xEF\xBB\xBF")) text.remove_prefix(3);
  std::vector<Line> lines;
  int number = 0;
  while (!text.empty()) {
    size_t end = text.find('\n');
    std::string_view line = text.substr(0, end);
    ++number;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.push_back({line, number});
    if (end == std::string_view::npos) break;
    text.remove_prefix(end + 1);
  }
  return lines;
}

std::vector<std::string_view> SplitFields(std::string_view line) {
  std::vector<std::string_view> fields;
  while (true) {
    size_t comma = line.find(',');
    std::string_view f = line.substr(0, comma);
    while (!f.empty() && (f.front() == ' ' || f.front() == '\t')) f.remove_prefix(1);
    while (!f.empty() && (f.back() == ' ' || f.back() == '\t')) f.remove_suffix(1);
    fields.push_back(f);
    if (comma == std::string_view::npos) break;
    line.remove_prefix(comma + 1);
  }
  return fields;
}

bool IsBlank(std::string_view line) {
  return std::all_of(line.begin(), line.end(), [](char c) { return c == ' ' || c == '\t'; });
}

Error ParseError(const std::string& source, int line, std::string message) {
  return MakeError(ErrorCode::kParse, fmt::format("{}:{}: {}", source, line, message));
}

// Splits a CSV data row that must have as many fields as the header.
Result<std::vector<std::string_view>> SplitRow(std::string_view text, size_t header_size,
                                               const std::string& source, int line) {
  auto fields = SplitFields(text);
  if (fields.size() != header_size) {
    return ParseError(source, line,
                      fmt::format("{} columns, the header has {}", fields.size(), header_size));
  }
  return fields;
}

// Parses a finite number; errors name the file, line, column number and column name.
Result<double> ParseNumber(std::string_view field, const std::string& source, int line,
                           size_t column, std::string_view column_name) {
  double value = 0.0;
  const char* begin = field.data();
  const char* end = field.data() + field.size();
  if (!field.empty() && field.front() == '+') ++begin;
  auto [ptr, ec] = std::from_chars(begin, end, value);
  if (field.empty() || ec != std::errc() || ptr != end) {
    return ParseError(source, line,
                      fmt::format("column {} ('{}'): '{}' is not a number", column + 1,
                                  column_name, field));
  }
  if (!std::isfinite(value)) {
    return ParseError(source, line,
                      fmt::format("column {} ('{}'): non-finite value '{}'", column + 1,
                                  column_name, field));
  }
  return value;
}

float ClampWeight(double w) { return static_cast<float>(std::clamp(w, 0.0, 1.0)); }

// Checks that every mapped blendshape (0..50) has a column; tongueOut may be absent.
Status RequireMappedColumns(const std::vector<int>& column_to_index, const std::string& source,
                            int line) {
  std::array<bool, arkit::kNumBlendshapes> seen{};
  for (int idx : column_to_index) {
    if (idx >= 0) seen[idx] = true;
  }
  std::string missing;
  for (int i = 0; i < arkit::kNumMapped; ++i) {
    if (!seen[i]) missing += (missing.empty() ? "" : ", ") + std::string(arkit::Names()[i]);
  }
  if (!missing.empty()) return ParseError(source, line, "missing blendshape columns: " + missing);
  return Ok();
}

// ---- Live Link Face ----------------------------------------------------------------------

enum LlfColumn {
  kLlfIgnore = -100, kLlfTimecode, kLlfHeadYaw, kLlfHeadPitch, kLlfHeadRoll, kLlfLeftYaw,
  kLlfLeftPitch, kLlfLeftRoll, kLlfRightYaw, kLlfRightPitch, kLlfRightRoll,
};

// "HH:MM:SS:FF.fff" -> (seconds, frame) ; frames are converted once the rate is known.
struct Timecode {
  double seconds = 0;   // HH*3600 + MM*60 + SS
  double frame = 0;     // FF.fff
};

std::optional<Timecode> ParseTimecode(std::string_view s) {
  int parts[3];
  for (int& p : parts) {
    size_t colon = s.find(':');
    if (colon == std::string_view::npos) return std::nullopt;
    auto [ptr, ec] = std::from_chars(s.data(), s.data() + colon, p);
    if (ec != std::errc() || ptr != s.data() + colon) return std::nullopt;
    s.remove_prefix(colon + 1);
  }
  double frame = 0;
  auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), frame);
  if (s.empty() || ec != std::errc() || ptr != s.data() + s.size() || frame < 0) {
    return std::nullopt;
  }
  return Timecode{parts[0] * 3600.0 + parts[1] * 60.0 + parts[2], frame};
}

}  // namespace

const char* ToString(SequenceFormat format) {
  switch (format) {
    case SequenceFormat::kLiveLinkFaceCsv: return "Live Link Face CSV";
    case SequenceFormat::kFaceCapTxt: return "Face Cap text export";
    case SequenceFormat::kRecordingCsv: return "splatcast recording CSV";
  }
  return "?";
}

Result<Frames> ParseLiveLinkFaceCsv(std::string_view text, const std::string& source) {
  auto lines = SplitLines(text);
  size_t first = 0;
  while (first < lines.size() && IsBlank(lines[first].text)) ++first;
  if (first == lines.size()) return ParseError(source, 1, "empty file (no header)");
  const Line& header_line = lines[first];
  auto header = SplitFields(header_line.text);
  std::vector<int> columns(header.size());
  bool has_head = false, has_eyes = false;
  for (size_t c = 0; c < header.size(); ++c) {
    std::string_view name = header[c];
    static constexpr std::pair<std::string_view, int> kPose[] = {
        {"Timecode", kLlfTimecode},       {"HeadYaw", kLlfHeadYaw},
        {"HeadPitch", kLlfHeadPitch},     {"HeadRoll", kLlfHeadRoll},
        {"LeftEyeYaw", kLlfLeftYaw},      {"LeftEyePitch", kLlfLeftPitch},
        {"LeftEyeRoll", kLlfLeftRoll},    {"RightEyeYaw", kLlfRightYaw},
        {"RightEyePitch", kLlfRightPitch}, {"RightEyeRoll", kLlfRightRoll},
        {"BlendShapeCount", kLlfIgnore},
    };
    int kind = -1000;
    for (auto& [n, k] : kPose) {
      if (name == n) kind = k;
    }
    if (kind == -1000) {
      auto idx = arkit::IndexOf(name);
      if (!idx) {
        return ParseError(source, header_line.number,
                          fmt::format("column {}: unknown column name '{}'", c + 1, name));
      }
      kind = *idx;
    }
    if (kind == kLlfHeadYaw || kind == kLlfHeadPitch || kind == kLlfHeadRoll) has_head = true;
    if (kind >= kLlfLeftYaw && kind <= kLlfRightRoll) has_eyes = true;
    columns[c] = kind;
  }
  SPLATCAST_RETURN_IF_ERROR(RequireMappedColumns(columns, source, header_line.number));

  Frames frames;
  std::vector<Timecode> timecodes;
  bool has_timecode = std::find(columns.begin(), columns.end(), kLlfTimecode) != columns.end();
  for (size_t l = first + 1; l < lines.size(); ++l) {
    const Line& line = lines[l];
    if (IsBlank(line.text)) continue;
    SPLATCAST_ASSIGN_OR_RETURN(auto fields, SplitRow(line.text, header.size(), source, line.number));
    arkit::BlendshapeFrame f;
    f.has_head_rotation = has_head;
    f.has_eyes = has_eyes;
    Timecode tc;
    for (size_t c = 0; c < fields.size(); ++c) {
      const int kind = columns[c];
      if (kind == kLlfIgnore) continue;
      if (kind == kLlfTimecode) {
        auto t = ParseTimecode(fields[c]);
        if (!t) {
          return ParseError(source, line.number,
                            fmt::format("column {} ('Timecode'): '{}' is not HH:MM:SS:FF.fff",
                                        c + 1, fields[c]));
        }
        tc = *t;
        continue;
      }
      SPLATCAST_ASSIGN_OR_RETURN(double v, ParseNumber(fields[c], source, line.number, c, header[c]));
      switch (kind) {
        case kLlfHeadYaw: f.head_rotation[1] = float(v); break;
        case kLlfHeadPitch: f.head_rotation[0] = float(v); break;
        case kLlfHeadRoll: f.head_rotation[2] = float(v); break;
        case kLlfLeftYaw: f.left_eye[1] = float(v); break;
        case kLlfLeftPitch: f.left_eye[0] = float(v); break;
        case kLlfRightYaw: f.right_eye[1] = float(v); break;
        case kLlfRightPitch: f.right_eye[0] = float(v); break;
        case kLlfLeftRoll:
        case kLlfRightRoll: break;  // BlendshapeFrame keeps pitch and yaw only
        default: f.weights[kind] = ClampWeight(v); break;
      }
    }
    f.sequence = frames.size();
    frames.push_back(f);
    timecodes.push_back(tc);
  }
  if (frames.empty()) return ParseError(source, header_line.number, "no data rows after the header");
  if (has_timecode) {
    // FF counts frames at the timecode rate: 60 fps when any FF reaches 30, else 30 fps.
    double max_frame = 0;
    for (auto& tc : timecodes) max_frame = std::max(max_frame, tc.frame);
    if (max_frame >= 60) {
      return ParseError(source, header_line.number,
                        fmt::format("Timecode frame field reaches {}, above a 60 fps rate",
                                    max_frame));
    }
    const double fps = max_frame >= 30 ? 60.0 : 30.0;
    for (size_t i = 0; i < frames.size(); ++i) {
      frames[i].timestamp_s = timecodes[i].seconds + timecodes[i].frame / fps;
    }
  }
  return frames;
}

// ---- Face Cap ------------------------------------------------------------------------------

Result<Frames> ParseFaceCapTxt(std::string_view text, const std::string& source) {
  constexpr size_t kPoseFields = 12;  // "k", t, hx, hy, hz, hrx, hry, hrz, elx, ely, erx, ery
  static constexpr std::string_view kPoseNames[kPoseFields] = {
      "k", "t", "hx", "hy", "hz", "hrx", "hry", "hrz", "elx", "ely", "erx", "ery"};
  auto lines = SplitLines(text);
  // Without a "bs" line the weights are in Face Cap's own order.
  std::vector<int> order(arkit::OrderSize(arkit::IndexOrder::kFaceCap));
  {
    auto table = arkit::OrderToCanonical(arkit::IndexOrder::kFaceCap);
    order.assign(table.begin(), table.end());
  }
  bool have_bs = false;
  Frames frames;
  for (const Line& line : lines) {
    if (IsBlank(line.text)) continue;
    auto fields = SplitFields(line.text);
    const std::string_view tag = fields[0];
    if (tag == "info") continue;
    if (tag == "bs") {
      if (!frames.empty()) {
        return ParseError(source, line.number, "'bs' line after keyframes");
      }
      order.clear();
      for (size_t c = 1; c < fields.size(); ++c) {
        auto idx = arkit::IndexOf(fields[c]);
        if (!idx) {
          return ParseError(source, line.number,
                            fmt::format("column {}: unknown blendshape name '{}'", c + 1,
                                        fields[c]));
        }
        order.push_back(*idx);
      }
      SPLATCAST_RETURN_IF_ERROR(RequireMappedColumns(order, source, line.number));
      have_bs = true;
      continue;
    }
    if (tag != "k") {
      return ParseError(source, line.number,
                        fmt::format("unknown line tag '{}' (expected info, bs or k)", tag));
    }
    if (fields.size() != kPoseFields + order.size()) {
      return ParseError(source, line.number,
                        fmt::format("{} columns, expected {} (k, time, 10 pose values and {} "
                                    "weights{})",
                                    fields.size(), kPoseFields + order.size(), order.size(),
                                    have_bs ? " as the 'bs' line lists" : ""));
    }
    double v[kPoseFields];
    for (size_t c = 1; c < kPoseFields; ++c) {
      SPLATCAST_ASSIGN_OR_RETURN(v[c], ParseNumber(fields[c], source, line.number, c, kPoseNames[c]));
    }
    arkit::BlendshapeFrame f;
    f.timestamp_s = v[1] * 1e-3;  // milliseconds, per the Diffeomorphic importer
    f.head_translation = {float(v[2] * 0.01), float(v[3] * 0.01), float(v[4] * 0.01)};
    f.head_rotation = {float(v[5] * kDegToRad), float(v[6] * kDegToRad), float(v[7] * kDegToRad)};
    f.left_eye = {float(v[8] * kDegToRad), float(v[9] * kDegToRad)};
    f.right_eye = {float(v[10] * kDegToRad), float(v[11] * kDegToRad)};
    f.has_head_rotation = f.has_head_translation = f.has_eyes = true;
    for (size_t c = 0; c < order.size(); ++c) {
      const size_t col = kPoseFields + c;
      SPLATCAST_ASSIGN_OR_RETURN(
          double w, ParseNumber(fields[col], source, line.number, col, arkit::Names()[order[c]]));
      f.weights[order[c]] = ClampWeight(w);
    }
    f.sequence = frames.size();
    frames.push_back(f);
  }
  if (frames.empty()) return ParseError(source, 1, "no keyframe ('k') lines");
  return frames;
}

// ---- splatcast recording ---------------------------------------------------------------

namespace {

constexpr std::string_view kRecordingPose[] = {
    "timestamp_s", "receive_time_us", "sequence",       "head_pitch",     "head_yaw",
    "head_roll",   "head_tx",         "head_ty",        "head_tz",        "left_eye_pitch",
    "left_eye_yaw", "right_eye_pitch", "right_eye_yaw",
};

}  // namespace

std::string RecordingHeader() {
  std::string h;
  for (auto n : kRecordingPose) h += std::string(n) + ",";
  for (int i = 0; i < arkit::kNumBlendshapes; ++i) {
    h += arkit::Names()[i];
    if (i + 1 < arkit::kNumBlendshapes) h += ",";
  }
  return h;
}

namespace {

Result<arkit::BlendshapeFrame> ParseRecordingRow(const Line& line,
                                               const std::vector<std::string_view>& header,
                                               const std::vector<int>& columns,
                                               const std::string& source) {
  SPLATCAST_ASSIGN_OR_RETURN(auto fields, SplitRow(line.text, header.size(), source, line.number));
  arkit::BlendshapeFrame f;
  bool head_rot = false, head_t = false, eyes = false;
  for (size_t c = 0; c < fields.size(); ++c) {
    const int kind = columns[c];
    if (kind < 0 && fields[c].empty()) continue;  // absent pose group
    SPLATCAST_ASSIGN_OR_RETURN(double v, ParseNumber(fields[c], source, line.number, c, header[c]));
    if (kind >= 0) {
      f.weights[kind] = ClampWeight(v);
      continue;
    }
    const int p = -1 - kind;
    // Integers and float poses from a double: out of range would be undefined behaviour, and
    // no clock, counter or pose in a real recording comes near these bounds.
    const bool integer = p == 1 || p == 2;
    if ((integer && (v < 0 || v > 0x1p53)) || (!integer && p > 2 && std::abs(v) > 1e6)) {
      return ParseError(source, line.number,
                        fmt::format("column {} ('{}'): {} is out of range", c + 1, header[c],
                                    fields[c]));
    }
    switch (p) {
      case 0: f.timestamp_s = v; break;
      case 1: f.receive_time_us = int64_t(v); break;
      case 2: f.sequence = uint64_t(v); break;
      case 3: case 4: case 5: f.head_rotation[p - 3] = float(v); head_rot = true; break;
      case 6: case 7: case 8: f.head_translation[p - 6] = float(v); head_t = true; break;
      case 9: case 10: f.left_eye[p - 9] = float(v); eyes = true; break;
      case 11: case 12: f.right_eye[p - 11] = float(v); eyes = true; break;
      default: break;
    }
  }
  f.has_head_rotation = head_rot;
  f.has_head_translation = head_t;
  f.has_eyes = eyes;
  return f;
}

}  // namespace

Result<Frames> ParseRecordingCsv(std::string_view text, const std::string& source) {
  auto lines = SplitLines(text);
  size_t first = 0;
  while (first < lines.size() && IsBlank(lines[first].text)) ++first;
  if (first == lines.size()) return ParseError(source, 1, "empty file (no header)");
  const Line& header_line = lines[first];
  auto header = SplitFields(header_line.text);
  // Pose columns by name (kind < 0: -1 - pose index), blendshapes by name.
  std::vector<int> columns(header.size());
  std::vector<int> blend_columns;
  for (size_t c = 0; c < header.size(); ++c) {
    auto pose = std::find(std::begin(kRecordingPose), std::end(kRecordingPose), header[c]);
    if (pose != std::end(kRecordingPose)) {
      columns[c] = -1 - int(pose - std::begin(kRecordingPose));
      continue;
    }
    auto idx = arkit::IndexOf(header[c]);
    if (!idx) {
      return ParseError(source, header_line.number,
                        fmt::format("column {}: unknown column name '{}'", c + 1, header[c]));
    }
    columns[c] = *idx;
    blend_columns.push_back(*idx);
  }
  SPLATCAST_RETURN_IF_ERROR(RequireMappedColumns(blend_columns, source, header_line.number));
  Frames frames;
  // A last row without its newline is a write cut short (a crash, a full disk): dropped if it
  // does not parse, so a killed recording keeps every complete row.
  const bool unterminated = !text.ends_with('\n');
  for (size_t l = first + 1; l < lines.size(); ++l) {
    const Line& line = lines[l];
    if (IsBlank(line.text)) continue;
    const bool torn_tail = unterminated && l + 1 == lines.size();
    auto row = ParseRecordingRow(line, header, columns, source);
    if (!row) {
      if (torn_tail && !frames.empty()) break;
      return Unexpected(row.error());
    }
    frames.push_back(*row);
  }
  if (frames.empty()) return ParseError(source, header_line.number, "no data rows after the header");
  return frames;
}


Result<SequenceFormat> DetectFormat(std::string_view text, const std::string& source) {
  for (const Line& line : SplitLines(text)) {
    if (IsBlank(line.text)) continue;
    if (line.text.starts_with("Timecode")) return SequenceFormat::kLiveLinkFaceCsv;
    if (line.text.starts_with("timestamp_s")) return SequenceFormat::kRecordingCsv;
    if (line.text.starts_with("info,") || line.text.starts_with("bs,") ||
        line.text.starts_with("k,")) {
      return SequenceFormat::kFaceCapTxt;
    }
    return ParseError(source, line.number,
                      "unrecognised sequence format: expected a Live Link Face CSV ('Timecode,"
                      "...'), a splatcast recording ('timestamp_s,...') or a Face Cap export "
                      "('info,' / 'bs,' / 'k,' lines)");
  }
  return ParseError(source, 1, "empty file");
}

Result<Frames> ParseSequence(std::string_view text, const std::string& source) {
  SPLATCAST_ASSIGN_OR_RETURN(auto format, DetectFormat(text, source));
  switch (format) {
    case SequenceFormat::kLiveLinkFaceCsv: return ParseLiveLinkFaceCsv(text, source);
    case SequenceFormat::kFaceCapTxt: return ParseFaceCapTxt(text, source);
    case SequenceFormat::kRecordingCsv: return ParseRecordingCsv(text, source);
  }
  return ParseError(source, 1, "unknown format");
}

Result<Frames> ReadSequence(const std::filesystem::path& path) {
  SPLATCAST_ASSIGN_OR_RETURN(std::string text, core::ReadFileText(path));
  return ParseSequence(text, path.string());
}

Eigen::MatrixXd WeightsMatrix(const Frames& frames) {
  Eigen::MatrixXd x(static_cast<Eigen::Index>(frames.size()), arkit::kNumMapped);
  for (size_t t = 0; t < frames.size(); ++t) {
    for (int j = 0; j < arkit::kNumMapped; ++j) x(Eigen::Index(t), j) = frames[t].weights[j];
  }
  return x;
}

// ---- RecordingWriter -------------------------------------------------------------------

void RecordingWriter::FileCloser::operator()(std::FILE* f) const {
  if (f) std::fclose(f);
}

RecordingWriter::RecordingWriter(std::filesystem::path path, std::FILE* file, Options options)
    : path_(std::move(path)), file_(file), options_(options) {}

RecordingWriter::~RecordingWriter() { (void)Flush(); }  // as fclose would have flushed stdio

RecordingWriter& RecordingWriter::operator=(RecordingWriter&& other) noexcept {
  if (this != &other) {
    (void)Flush();
    path_ = std::move(other.path_);
    file_ = std::move(other.file_);
    options_ = other.options_;
    frames_written_ = other.frames_written_;
    bytes_written_ = other.bytes_written_;
    since_flush_ = other.since_flush_;
    pending_ = std::move(other.pending_);
  }
  return *this;
}

Result<RecordingWriter> RecordingWriter::Open(const std::filesystem::path& path, Options options) {
  if (options.flush_every_frames < 1) {
    return MakeError(ErrorCode::kInvalidArgument,
                     fmt::format("{}: flush_every_frames must be >= 1, got {}", path.string(),
                                 options.flush_every_frames));
  }
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) {
    return MakeError(ErrorCode::kIo, fmt::format("{}: cannot open for writing: {}", path.string(),
                                                 std::strerror(errno)));
  }
  // Unbuffered: every Flush is one write() of whole rows (see pending_).
  std::setvbuf(f, nullptr, _IONBF, 0);
  RecordingWriter writer(path, f, options);
  const std::string header = RecordingHeader() + "\n";
  if (std::fputs(header.c_str(), f) < 0 || std::fflush(f) != 0) {
    return MakeError(ErrorCode::kIo, fmt::format("{}: write failed: {}", path.string(),
                                                 std::strerror(errno)));
  }
  writer.bytes_written_ = int64_t(header.size());
  return writer;
}

Status RecordingWriter::Append(const arkit::BlendshapeFrame& f) {
  if (!file_) {
    return MakeError(ErrorCode::kInvalidArgument, path_.string() + ": writer is closed");
  }
  fmt::memory_buffer row;
  auto out = std::back_inserter(row);
  fmt::format_to(out, "{:.6f},{},{},", f.timestamp_s, f.receive_time_us, f.sequence);
  if (f.has_head_rotation) {
    fmt::format_to(out, "{:.7g},{:.7g},{:.7g},", f.head_rotation[0], f.head_rotation[1],
                   f.head_rotation[2]);
  } else {
    fmt::format_to(out, ",,,");
  }
  if (f.has_head_translation) {
    fmt::format_to(out, "{:.7g},{:.7g},{:.7g},", f.head_translation[0], f.head_translation[1],
                   f.head_translation[2]);
  } else {
    fmt::format_to(out, ",,,");
  }
  if (f.has_eyes) {
    fmt::format_to(out, "{:.7g},{:.7g},{:.7g},{:.7g}", f.left_eye[0], f.left_eye[1],
                   f.right_eye[0], f.right_eye[1]);
  } else {
    fmt::format_to(out, ",,,");
  }
  for (int i = 0; i < arkit::kNumBlendshapes; ++i) fmt::format_to(out, ",{:.7g}", f.weights[i]);
  row.push_back('\n');
  pending_.append(row.data(), row.size());
  ++frames_written_;
  bytes_written_ += int64_t(row.size());
  if (++since_flush_ >= options_.flush_every_frames) return Flush();
  return Ok();
}

Status RecordingWriter::Flush() {
  if (!file_) return Ok();
  since_flush_ = 0;
  if (!pending_.empty()) {
    const size_t size = pending_.size();
    const size_t written = std::fwrite(pending_.data(), 1, size, file_.get());
    pending_.clear();
    if (written != size) {
      return MakeError(ErrorCode::kIo, fmt::format("{}: write failed at frame {}: {}",
                                                   path_.string(), frames_written_,
                                                   std::strerror(errno)));
    }
  }
  if (std::fflush(file_.get()) != 0) {
    return MakeError(ErrorCode::kIo, fmt::format("{}: flush failed: {}", path_.string(),
                                                 std::strerror(errno)));
  }
  return Ok();
}

Status RecordingWriter::Close() {
  if (!file_) return Ok();
  Status flushed = Flush();
  std::FILE* f = file_.release();
  if (std::fclose(f) != 0 && flushed) {
    return MakeError(ErrorCode::kIo, fmt::format("{}: close failed: {}", path_.string(),
                                                 std::strerror(errno)));
  }
  return flushed;
}

}  // namespace splatcast::dataset
