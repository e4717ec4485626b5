// `splatcast eval --avatar` (ISI / ITF beside the mesh metrics) and `--drive` (cross-identity,
// ISI / ITF only) end to end through the CLI, on a tiny synthetic benchmark.
#include <algorithm>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <splatcast/core/file.h>
#include <splatcast/test/support.h>

namespace splatcast {
namespace {

std::vector<std::string> Cells(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, '|')) {
    const size_t b = cell.find_first_not_of(' '), e = cell.find_last_not_of(' ');
    if (b != std::string::npos) out.push_back(cell.substr(b, e - b + 1));
  }
  return out;
}

// Table rows after the two header lines, as cells.
std::vector<std::vector<std::string>> Rows(const std::string& markdown) {
  std::vector<std::vector<std::string>> rows;
  std::stringstream ss(markdown);
  std::string line;
  int n = 0;
  while (std::getline(ss, line))
    if (n++ >= 2 && !line.empty()) rows.push_back(Cells(line));
  return rows;
}

class EvalCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = test::ScratchDir().string();
    bin_ = (test::BinaryDir() / "tools" / "splatcast").string() + " -q --log-level warn";
    const std::string d = dir_ + "/";
    ok_ = test::RunCommand(bin_ + " synth model --out " + d + "model.npz --seed 0 > /dev/null") == 0 &&
          test::RunCommand(bin_ + " synth refmeshes --model " + d + "model.npz --out " + d +
                           "ref > /dev/null") == 0 &&
          test::RunCommand(bin_ + " fit-prior --model " + d + "model.npz --meshes " + d +
                           "ref --out " + d + "prior.npz > /dev/null") == 0 &&
          test::RunCommand(bin_ + " synth pairs --model " + d + "model.npz --seed 1 --frames 100 --out " +
                           d + "s1.npz > /dev/null") == 0 &&
          test::RunCommand(bin_ + " synth pairs --model " + d + "model.npz --seed 2 --frames 60 --out " +
                           d + "s2.npz > /dev/null") == 0 &&
          test::RunCommand(bin_ + " synth avatar --model " + d + "model.npz --gaussians 6000 --out " +
                           d + "avatar > /dev/null") == 0;
  }
  static inline std::string dir_, bin_;
  static inline bool ok_ = false;
};

TEST_F(EvalCli, SelfReenactmentTableHasIsiAndItf) {
  ASSERT_TRUE(ok_) << "benchmark generation failed in " << dir_;
  const std::string d = dir_ + "/";
  ASSERT_EQ(test::RunCommand(bin_ + " eval --flame " + d + "model.npz --prior " + d +
                             "prior.npz --data " + d + "s1.npz --split 0.8 --methods rr,rr+er,prior "
                             "--avatar " + d + "avatar --render-frames 12 --render-size 48 --markdown " +
                             d + "self.md --per-frame " + d + "self.csv > " + d + "self.txt"),
            0);
  auto md = core::ReadFileText(d + "self.md");
  ASSERT_TRUE(md.has_value());
  ASSERT_NE(md->find("| ISI | ITF (dB) | identical pairs |"), std::string::npos) << *md;
  const auto rows = Rows(*md);
  ASSERT_EQ(rows.size(), 4u) << *md;  // 3 methods + the rendered ground truth
  EXPECT_EQ(rows[3][0], "Ground truth (tracked)");
  for (const auto& r : rows) {
    ASSERT_EQ(r.size(), 15u) << *md;
    const double isi = std::atof(r[12].c_str()), itf = std::atof(r[13].c_str());
    EXPECT_GT(isi, 0.5) << r[0];
    EXPECT_LE(isi, 1.0) << r[0];
    EXPECT_GT(itf, 20.0) << r[0];
    EXPECT_NE(r[13], "inf") << r[0];
  }
  // The tracked sequence moves, so its adjacent frames are not identical.
  EXPECT_LT(std::atof(rows[3][12].c_str()), 1.0);
  EXPECT_EQ(rows[3][14], "0.0 %");
  // --per-frame: one column per scored method, one line per test frame (20 % of 100).
  auto csv = core::ReadFileText(d + "self.csv");
  ASSERT_TRUE(csv.has_value());
  EXPECT_EQ(csv->substr(0, csv->find('\n')), "frame,RR,RR+ER (lambda=1),W_ER (prior only)");
  EXPECT_EQ(std::count(csv->begin(), csv->end(), '\n'), 1 + 20);
}

TEST_F(EvalCli, CrossIdentityDriveReportsImageMetricsOnly) {
  ASSERT_TRUE(ok_) << "benchmark generation failed in " << dir_;
  const std::string d = dir_ + "/";
  ASSERT_EQ(test::RunCommand(bin_ + " eval --flame " + d + "model.npz --prior " + d +
                             "prior.npz --train " + d + "s2.npz --drive " + d +
                             "s1.npz --methods rr,rr+er --avatar " + d +
                             "avatar --render-frames 10 --render-size 48 --markdown " + d +
                             "drive.md > /dev/null"),
            0);
  auto md = core::ReadFileText(d + "drive.md");
  ASSERT_TRUE(md.has_value());
  const auto rows = Rows(*md);
  ASSERT_EQ(rows.size(), 2u) << *md;
  for (const auto& r : rows) {
    ASSERT_EQ(r.size(), 8u) << *md;
    EXPECT_EQ(r[5], "10");  // frames rendered
    EXPECT_GT(std::atof(r[1].c_str()), 0.5);
    EXPECT_GT(std::atof(r[2].c_str()), 20.0);
  }
  // Bad input: no avatar for --drive, a missing avatar folder.
  EXPECT_NE(test::RunCommand(bin_ + " eval --flame " + d + "model.npz --prior " + d +
                             "prior.npz --train " + d + "s2.npz --drive " + d + "s1.npz 2> /dev/null"),
            0);
  int status = 0;
  const std::string err = test::RunCommandOutput(
      bin_ + " eval --flame " + d + "model.npz --prior " + d + "prior.npz --data " + d +
          "s1.npz --avatar " + d + "no_such_avatar 2>&1",
      &status);
  EXPECT_NE(status, 0);
  EXPECT_NE(err.find("no_such_avatar"), std::string::npos) << err;
}

}  // namespace
}  // namespace splatcast
