#include <splatcast/test/support.h>

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <sys/wait.h>
#include <unistd.h>

namespace splatcast::test {

std::filesystem::path SourceDir() { return SPLATCAST_SOURCE_DIR; }
std::filesystem::path TestDataDir() { return SourceDir() / "tests" / "data"; }
std::filesystem::path BinaryDir() { return SPLATCAST_BINARY_DIR; }

std::filesystem::path ScratchDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  // Outside a test (SetUpTestSuite) the suite is shared by every ctest process running one of its
  // tests at the same time: one folder per process then.
  std::string name = info ? std::string(info->test_suite_name()) + "." + info->name()
                          : "suite_" + std::to_string(getpid());
  for (char& c : name) {
    if (c == '/') c = '_';
  }
  auto dir = BinaryDir() / "test_scratch" / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

std::filesystem::path SharedDataDir() {
  for (auto candidate : {SourceDir() / ".." / "shared" / "data", SourceDir() / "shared" / "data"}) {
    if (std::filesystem::is_directory(candidate)) return std::filesystem::canonical(candidate);
  }
  return {};
}

std::string PythonWithNumpy() { return SPLATCAST_PYTHON; }

int RunCommand(const std::string& command) {
  int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string RunCommandOutput(const std::string& command, int* status) {
  std::string out;
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) {
    if (status) *status = -1;
    return out;
  }
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), pipe)) > 0) out.append(buf.data(), n);
  int st = pclose(pipe);
  if (status) *status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return out;
}

}  // namespace splatcast::test
