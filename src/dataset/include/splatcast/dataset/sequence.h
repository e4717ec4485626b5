// ARKit mocap sequences on disk: the three formats splatcast reads, and its own recorder.
//
//   Live Link Face CSV   header "Timecode,BlendShapeCount,<52 names>,HeadYaw,...,RightEyeRoll";
//                        columns are matched BY NAME (the app's header order differs from its UDP
//                        order); angles in radians; Timecode HH:MM:SS:FF.fff.
//   Face Cap .txt        "info,..." / "bs,<names>" / "k,<ms>,hx,hy,hz,hrx,hry,hrz,elx,ely,erx,ery,
//                        <weights>"; angles in degrees, head position assumed cm (uncertain, see
//                        mocap-protocols.md §1.1), converted here to radians and metres.
//   Recording CSV        splatcast's own (RecordingWriter below); header starts "timestamp_s".
//
// Every reader returns frames in canonical index order with angles in radians, weights clamped to
// [0, 1], and rejects bad rows (wrong column count, NaN, unparsable numbers, unknown columns) with
// an error naming the file, the line and the column.
#pragma once

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include <splatcast/arkit/blendshapes.h>
#include <splatcast/core/result.h>

namespace splatcast::dataset {

using Frames = std::vector<arkit::BlendshapeFrame>;

enum class SequenceFormat { kLiveLinkFaceCsv, kFaceCapTxt, kRecordingCsv };
const char* ToString(SequenceFormat format);

// `source` names the text in error messages (usually the file path).
Result<Frames> ParseLiveLinkFaceCsv(std::string_view text, const std::string& source);
Result<Frames> ParseFaceCapTxt(std::string_view text, const std::string& source);
Result<Frames> ParseRecordingCsv(std::string_view text, const std::string& source);
// Detects the format from the first line.
Result<SequenceFormat> DetectFormat(std::string_view text, const std::string& source);
Result<Frames> ParseSequence(std::string_view text, const std::string& source);

// Reads a file in any of the three formats (detected from its first line). An empty sequence
// (header only) is an error: nothing downstream can use it.
Result<Frames> ReadSequence(const std::filesystem::path& path);

// (T, 51) matrix of the mapped weights (canonical indices 0..50), the mapper's input X.
Eigen::MatrixXd WeightsMatrix(const Frames& frames);

// Writes splatcast's recording CSV, one row per frame, for recording live mocap on the server.
// Rows are buffered by stdio and flushed every `flush_every_frames` frames (and on Flush/Close),
// so a crash loses at most that many frames and another process can tail the file. Not
// thread-safe: one writer thread per file.
//
// Columns: timestamp_s, receive_time_us, sequence, head_pitch, head_yaw, head_roll (rad),
// head_tx, head_ty, head_tz (m), left_eye_pitch, left_eye_yaw, right_eye_pitch, right_eye_yaw
// (rad), then the 52 Swift names in canonical order. A pose group the frame lacks is left empty.
class RecordingWriter {
 public:
  struct Options {
    int flush_every_frames = 30;  // 0.5 s at 60 Hz; 1 flushes every row
  };

  static Result<RecordingWriter> Open(const std::filesystem::path& path, Options options);
  static Result<RecordingWriter> Open(const std::filesystem::path& path) {
    return Open(path, Options{});
  }
  RecordingWriter(RecordingWriter&&) noexcept = default;
  RecordingWriter& operator=(RecordingWriter&& other) noexcept;  // flushes this one first
  ~RecordingWriter();

  Status Append(const arkit::BlendshapeFrame& frame);
  Status Flush();
  Status Close();
  int64_t frames_written() const { return frames_written_; }
  int64_t bytes_written() const { return bytes_written_; }  // header and rows, flushed or not
  const std::filesystem::path& path() const { return path_; }

 private:
  struct FileCloser {
    void operator()(std::FILE* f) const;
  };
  RecordingWriter(std::filesystem::path path, std::FILE* file, Options options);

  std::filesystem::path path_;
  std::unique_ptr<std::FILE, FileCloser> file_;
  Options options_;
  int64_t frames_written_ = 0;
  int64_t bytes_written_ = 0;
  int since_flush_ = 0;
  // Rows since the last flush. They reach the file only whole, in one write at Flush, so a
  // crash leaves no torn row behind (stdio would write out a full buffer mid-row).
  std::string pending_;
};

// The header line the writer emits (without newline); exposed for tests and docs.
std::string RecordingHeader();

}  // namespace splatcast::dataset
