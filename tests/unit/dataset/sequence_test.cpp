#include <splatcast/dataset/sequence.h>

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>

#include <splatcast/core/file.h>
#include <splatcast/test/support.h>

namespace splatcast::dataset {
namespace {

using arkit::IndexOf;

int Idx(std::string_view name) { return *IndexOf(name); }

TEST(LiveLinkFaceCsvTest, FixtureParsesByColumnName) {
  auto frames = ReadSequence(test::TestDataDir() / "dataset" / "llf_small.csv");
  ASSERT_TRUE(frames.has_value()) << frames.error().ToString();
  ASSERT_EQ(frames->size(), 3u);
  const auto& f = (*frames)[1];
  EXPECT_FLOAT_EQ(f.weights[Idx("jawOpen")], 0.6f);
  EXPECT_FLOAT_EQ(f.weights[Idx("jawRight")], 0.25f);  // header has JawRight before JawLeft
  EXPECT_FLOAT_EQ(f.weights[Idx("jawLeft")], 0.f);
  EXPECT_FLOAT_EQ(f.weights[Idx("mouthLeft")], 0.125f);
  EXPECT_FLOAT_EQ(f.weights[Idx("mouthRight")], 0.f);
  EXPECT_FLOAT_EQ(f.weights[Idx("eyeBlinkRight")], 1.f);  // 1.0033 clamped
  EXPECT_TRUE(f.has_head_rotation);
  EXPECT_FLOAT_EQ(f.head_rotation[0], -0.2f);  // pitch
  EXPECT_FLOAT_EQ(f.head_rotation[1], 0.1f);   // yaw
  EXPECT_FLOAT_EQ(f.head_rotation[2], 0.05f);  // roll
  EXPECT_FLOAT_EQ(f.left_eye[0], 0.02f);
  EXPECT_FLOAT_EQ(f.left_eye[1], 0.01f);
  EXPECT_FLOAT_EQ(f.right_eye[0], 0.03f);
  EXPECT_FLOAT_EQ(f.right_eye[1], -0.01f);
  // 10:00:00, frames 40 and 42 at 60 fps.
  EXPECT_NEAR((*frames)[0].timestamp_s, 36000 + 40.0 / 60, 1e-9);
  EXPECT_NEAR((*frames)[1].timestamp_s - (*frames)[0].timestamp_s, 2.0 / 60, 1e-9);
}

TEST(LiveLinkFaceCsvTest, RealTake) {
  auto dir = test::SharedDataDir();
  if (dir.empty()) GTEST_SKIP() << "no ../shared/data";
  auto path = dir / "livelinkface" / "alex_rom_3.csv";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " absent";
  auto frames = ReadSequence(path);
  ASSERT_TRUE(frames.has_value()) << frames.error().ToString();
  ASSERT_EQ(frames->size(), 4030u);
  // Values read from the file with Python's csv module, by header name.
  EXPECT_FLOAT_EQ(frames->front().weights[Idx("jawOpen")], 0.0190581698f);
  EXPECT_FLOAT_EQ(frames->front().weights[Idx("jawRight")], 0.0185036063f);
  EXPECT_FLOAT_EQ(frames->front().weights[Idx("mouthLeft")], 0.0444001928f);
  EXPECT_FLOAT_EQ(frames->front().weights[Idx("eyeBlinkRight")], 0.1236992255f);
  EXPECT_FLOAT_EQ(frames->back().weights[Idx("jawOpen")], 0.0064193583f);
  EXPECT_FLOAT_EQ(frames->front().left_eye[0], 0.1712819338f);
  const double duration = frames->back().timestamp_s - frames->front().timestamp_s;
  EXPECT_NEAR(duration, 134 + (54.561 - 31.652) / 60, 1e-6);
  auto x = WeightsMatrix(*frames);
  EXPECT_EQ(x.rows(), 4030);
  EXPECT_EQ(x.cols(), 51);
  EXPECT_LE(x.maxCoeff(), 1.0);
  EXPECT_GE(x.minCoeff(), 0.0);
}

std::string SmallHeader() {
  std::string h = "Timecode,BlendShapeCount";
  for (int i = 0; i < arkit::kNumBlendshapes; ++i) {
    std::string n(arkit::Names()[i]);
    n[0] = char(std::toupper(n[0]));
    h += "," + n;
  }
  return h;
}

std::string Row(const std::string& value_for_all) {
  std::string r = "00:00:01:00.000,61";
  for (int i = 0; i < arkit::kNumBlendshapes; ++i) r += "," + value_for_all;
  return r;
}

TEST(LiveLinkFaceCsvTest, BadInputNamesFileLineAndColumn) {
  const std::string h = SmallHeader();
  {
    auto r = ParseLiveLinkFaceCsv(h + "\n" + Row("0.1") + "\n" + Row("0.1") + ",0.5\n", "x.csv");
    ASSERT_FALSE(r.has_value());
    EXPECT_NE(r.error().message.find("x.csv:3"), std::string::npos) << r.error().message;
    EXPECT_NE(r.error().message.find("55 columns, the header has 54"), std::string::npos)
        << r.error().message;
  }
  {
    std::string row = Row("0.1");
    row.replace(row.rfind("0.1"), 3, "nan");
    auto r = ParseLiveLinkFaceCsv(h + "\n" + row + "\n", "x.csv");
    ASSERT_FALSE(r.has_value());
    EXPECT_NE(r.error().message.find("x.csv:2: column 54 ('TongueOut'): non-finite"),
              std::string::npos)
        << r.error().message;
  }
  {
    std::string row = Row("0.1");
    row.replace(row.find(",0.1"), 4, ",abc");
    auto r = ParseLiveLinkFaceCsv(h + "\n" + row + "\n", "x.csv");
    ASSERT_FALSE(r.has_value());
    EXPECT_NE(r.error().message.find("column 3 ('EyeBlinkLeft'): 'abc' is not a number"),
              std::string::npos)
        << r.error().message;
  }
  {
    auto r = ParseLiveLinkFaceCsv(h + ",Wobble\n", "x.csv");
    ASSERT_FALSE(r.has_value());
    EXPECT_NE(r.error().message.find("x.csv:1: column 55: unknown column name 'Wobble'"),
              std::string::npos)
        << r.error().message;
  }
  {
    auto r = ParseLiveLinkFaceCsv(h + "\n", "x.csv");
    ASSERT_FALSE(r.has_value());
    EXPECT_NE(r.error().message.find("no data rows"), std::string::npos);
  }
  {
    auto r = ParseLiveLinkFaceCsv("Timecode,JawOpen\n00:00:00:00.0,0.1\n", "x.csv");
    ASSERT_FALSE(r.has_value());
    EXPECT_NE(r.error().message.find("missing blendshape columns: eyeBlinkLeft"),
              std::string::npos)
        << r.error().message;
  }
  EXPECT_FALSE(ReadSequence("/nonexistent/take.csv").has_value());
  EXPECT_FALSE(ParseSequence("", "e.csv").has_value());
  EXPECT_FALSE(ParseSequence("hello,world\n", "e.csv").has_value());
}

TEST(FaceCapTxtTest, FixtureConvertsUnitsAndOrder) {
  auto frames = ReadSequence(test::TestDataDir() / "dataset" / "facecap_small.txt");
  ASSERT_TRUE(frames.has_value()) << frames.error().ToString();
  ASSERT_EQ(frames->size(), 2u);
  const auto& f = (*frames)[1];
  constexpr double d2r = std::numbers::pi / 180;
  EXPECT_NEAR(f.timestamp_s, 1.016, 1e-12);
  EXPECT_FLOAT_EQ(f.weights[Idx("jawOpen")], 0.6f);
  EXPECT_FLOAT_EQ(f.weights[Idx("browInnerUp")], 0.3f);
  EXPECT_FLOAT_EQ(f.weights[Idx("mouthSmileRight")], 0.6f);
  EXPECT_FLOAT_EQ(f.weights[Idx("mouthSmileLeft")], 0.f);
  EXPECT_NEAR(f.head_translation[2], 0.40, 1e-6);
  EXPECT_NEAR(f.head_rotation[0], 10 * d2r, 1e-6);
  EXPECT_NEAR(f.head_rotation[1], -20 * d2r, 1e-6);
  EXPECT_NEAR(f.head_rotation[2], 5 * d2r, 1e-6);
  EXPECT_NEAR(f.left_eye[0], 3 * d2r, 1e-6);
  EXPECT_NEAR(f.right_eye[1], 6 * d2r, 1e-6);
}

TEST(FaceCapTxtTest, BadInput) {
  auto r = ParseFaceCapTxt("k,1,2,3\n", "f.txt");
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("f.txt:1: 4 columns, expected 64"), std::string::npos)
      << r.error().message;
  auto r2 = ParseFaceCapTxt("bs,jawOpen,notAShape\n", "f.txt");
  ASSERT_FALSE(r2.has_value());
  EXPECT_NE(r2.error().message.find("unknown blendshape name 'notAShape'"), std::string::npos);
  auto r3 = ParseFaceCapTxt("info,x\n", "f.txt");
  ASSERT_FALSE(r3.has_value());
  EXPECT_NE(r3.error().message.find("no keyframe"), std::string::npos);
}

arkit::BlendshapeFrame MakeFrame(int i) {
  arkit::BlendshapeFrame f;
  for (int j = 0; j < arkit::kNumBlendshapes; ++j) f.weights[j] = float((i * 7 + j) % 11) / 10.f;
  f.timestamp_s = 1.5 + i / 60.0;
  f.receive_time_us = 1000000 + i * 16667;
  f.sequence = uint64_t(100 + i);
  f.has_head_rotation = i % 2 == 0;
  f.head_rotation = {0.1f * i, -0.05f, 0.02f};
  f.has_head_translation = i % 3 == 0;
  f.head_translation = {0.01f, 0.02f, -0.4f};
  f.has_eyes = i != 1;
  f.left_eye = {0.1f, -0.2f};
  f.right_eye = {0.15f, -0.25f};
  return f;
}

TEST(RecordingCsvTest, RoundTripAndContinuousFlush) {
  auto path = test::ScratchDir() / "rec.csv";
  auto writer = RecordingWriter::Open(path, {.flush_every_frames = 1});
  ASSERT_TRUE(writer.has_value()) << writer.error().ToString();
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(writer->Append(MakeFrame(i)).has_value());
  // Flushed after each row: another reader sees all 5 frames while the writer is still open.
  {
    auto live = ReadSequence(path);
    ASSERT_TRUE(live.has_value()) << live.error().ToString();
    EXPECT_EQ(live->size(), 5u);
  }
  ASSERT_TRUE(writer->Close().has_value());
  EXPECT_FALSE(writer->Append(MakeFrame(9)).has_value());
  auto frames = ReadSequence(path);
  ASSERT_TRUE(frames.has_value()) << frames.error().ToString();
  ASSERT_EQ(frames->size(), 5u);
  for (int i = 0; i < 5; ++i) {
    const auto want = MakeFrame(i);
    const auto& got = (*frames)[i];
    for (int j = 0; j < arkit::kNumBlendshapes; ++j) EXPECT_FLOAT_EQ(got.weights[j], want.weights[j]);
    EXPECT_NEAR(got.timestamp_s, want.timestamp_s, 1e-6);
    EXPECT_EQ(got.receive_time_us, want.receive_time_us);
    EXPECT_EQ(got.sequence, want.sequence);
    EXPECT_EQ(got.has_head_rotation, want.has_head_rotation);
    EXPECT_EQ(got.has_head_translation, want.has_head_translation);
    EXPECT_EQ(got.has_eyes, want.has_eyes);
    if (want.has_head_rotation) {
      EXPECT_FLOAT_EQ(got.head_rotation[0], want.head_rotation[0]);
    }
    if (want.has_head_translation) {
      EXPECT_FLOAT_EQ(got.head_translation[2], -0.4f);
    }
    if (want.has_eyes) {
      EXPECT_FLOAT_EQ(got.right_eye[1], -0.25f);
    }
  }
}

TEST(RecordingCsvTest, BufferedUntilFlush) {
  auto path = test::ScratchDir() / "rec.csv";
  auto writer = RecordingWriter::Open(path, {.flush_every_frames = 1000});
  ASSERT_TRUE(writer.has_value());
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(writer->Append(MakeFrame(i)).has_value());
  auto before = core::ReadFileText(path);
  ASSERT_TRUE(before.has_value());
  EXPECT_EQ(*before, RecordingHeader() + "\n");  // header only: rows still in the stdio buffer
  const int64_t counted = writer->bytes_written();  // what the server's quota sees, flushed or not
  ASSERT_TRUE(writer->Flush().has_value());
  EXPECT_EQ(counted, int64_t(std::filesystem::file_size(path)));
  auto after = ReadSequence(path);
  ASSERT_TRUE(after.has_value());
  EXPECT_EQ(after->size(), 3u);
  EXPECT_FALSE(RecordingWriter::Open("/nonexistent/dir/rec.csv").has_value());
}

// A crash (SIGKILL) can stop the writer at any point. Between flushes the file on disk must
// hold whole rows only: 40 rows are far more than one stdio buffer (4 KB), which used to be
// written out mid-row on its own and leave a torn last line (found by scripts/load/faults.py
// kill).
TEST(RecordingCsvTest, OnlyWholeRowsReachTheDiskBetweenFlushes) {
  auto path = test::ScratchDir() / "rec.csv";
  auto writer = RecordingWriter::Open(path, {.flush_every_frames = 1000});
  ASSERT_TRUE(writer.has_value());
  for (int i = 0; i < 40; ++i) {
    ASSERT_TRUE(writer->Append(MakeFrame(i)).has_value());
    auto on_disk = core::ReadFileText(path);
    ASSERT_TRUE(on_disk.has_value());
    ASSERT_FALSE(on_disk->empty());
    ASSERT_EQ(on_disk->back(), '\n') << "torn row on disk after frame " << i;
  }
  ASSERT_TRUE(writer->Flush().has_value());
  auto frames = ReadSequence(path);
  ASSERT_TRUE(frames.has_value()) << frames.error().ToString();
  EXPECT_EQ(frames->size(), 40u);
}

// And a file cut at any byte (a torn write from an older writer, a full disk) still gives every
// complete row: an unterminated last row that does not parse is dropped, not a reason to
// reject the whole recording.
TEST(RecordingCsvTest, CutAtAnyByteKeepsTheCompleteRows) {
  auto path = test::ScratchDir() / "rec.csv";
  {
    auto writer = RecordingWriter::Open(path, {.flush_every_frames = 1});
    ASSERT_TRUE(writer.has_value());
    for (int i = 0; i < 4; ++i) ASSERT_TRUE(writer->Append(MakeFrame(i)).has_value());
    ASSERT_TRUE(writer->Close().has_value());
  }
  auto text = core::ReadFileText(path);
  ASSERT_TRUE(text.has_value());
  const size_t header_end = text->find('\n') + 1;
  for (size_t cut = header_end; cut <= text->size(); ++cut) {
    const std::string_view part(text->data(), cut);
    size_t complete = 0;
    for (size_t i = header_end; i < cut; ++i) complete += (*text)[i] == '\n';
    auto frames = ParseRecordingCsv(part, "cut.csv");
    if (complete == 0 && (cut == header_end || (*text)[cut - 1] != '\n')) {
      // Nothing complete yet, unless the one unterminated row happens to parse whole.
      if (!frames.has_value()) continue;
    }
    ASSERT_TRUE(frames.has_value()) << "cut at " << cut << ": " << frames.error().ToString();
    ASSERT_GE(frames->size(), complete) << "cut at " << cut;
    ASSERT_LE(frames->size(), complete + 1) << "cut at " << cut;
    for (size_t k = 0; k < complete; ++k) {
      EXPECT_EQ((*frames)[k].sequence, MakeFrame(int(k)).sequence);
    }
  }
  // A malformed row that is terminated is still an error naming the line.
  auto bad = ParseRecordingCsv(RecordingHeader() + "\n1,2,3\n", "r.csv");
  EXPECT_FALSE(bad.has_value());
}

TEST(RecordingCsvTest, BadRows) {
  const std::string h = RecordingHeader();
  auto r = ParseRecordingCsv(h + "\n1,2,3\n", "r.csv");
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("r.csv:2: 3 columns, the header has 65"), std::string::npos)
      << r.error().message;
  auto r2 = ParseRecordingCsv("timestamp_s,bogus\n", "r.csv");
  ASSERT_FALSE(r2.has_value());
  EXPECT_NE(r2.error().message.find("unknown column name 'bogus'"), std::string::npos);
}

// Found by recording_csv_fuzzer: finite values beyond the integer and float ranges were cast
// anyway (undefined behaviour). Each is now an error naming the column.
TEST(RecordingCsvTest, OutOfRangeNumbersAreErrorsNotCasts) {
  const std::string zeros = [] {
    std::string z;
    for (int i = 0; i < arkit::kNumBlendshapes; ++i) z += ",0";
    return z;
  }();
  struct Case {
    const char* pose;  // the 13 pose columns
    const char* column;
  };
  for (const Case& c : {Case{"0,1e300,0,,,,,,,,,,", "receive_time_us"},
                        Case{"0,0,-1,,,,,,,,,,", "sequence"},
                        Case{"0,0,1e19,,,,,,,,,,", "sequence"},
                        Case{"0,0,0,1e300,0,0,,,,,,,", "head_pitch"},
                        Case{"0,0,0,,,,0,0,-1e39,,,,", "head_tz"},
                        Case{"0,0,0,,,,,,,0,0,0,1e10", "right_eye_yaw"}}) {
    auto r = ParseRecordingCsv(RecordingHeader() + "\n" + c.pose + zeros + "\n", "r.csv");
    ASSERT_FALSE(r.has_value()) << c.pose;
    EXPECT_NE(r.error().message.find(std::string("('") + c.column + "')"), std::string::npos)
        << r.error().message;
    EXPECT_NE(r.error().message.find("out of range"), std::string::npos) << r.error().message;
  }
  auto ok = ParseRecordingCsv(RecordingHeader() + "\n1.5,1765000000000000,7,0.1,-0.2,0.3,0,0,0.5,,,," +
                                  zeros + "\n", "r.csv");
  ASSERT_TRUE(ok.has_value()) << ok.error().message;
  EXPECT_EQ((*ok)[0].receive_time_us, 1765000000000000);
  EXPECT_EQ((*ok)[0].sequence, 7u);
  // The fuzzer's own input (tests/data/dataset/fuzz-recording-out-of-range.csv) is refused too.
  auto text = core::ReadFileText(test::SourceDir() / "tests/data/dataset/fuzz-recording-out-of-range.csv");
  ASSERT_TRUE(text.has_value());
  EXPECT_FALSE(ParseRecordingCsv(*text, "fuzz.csv").has_value());
}

}  // namespace
}  // namespace splatcast::dataset
